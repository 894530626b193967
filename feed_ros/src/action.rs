//! Actions on the interface's table (`feed_msgs::topics::ActionSpec`): the QoS both sides use
//! (rcl_action's, so rclpy's ActionClient and ActionServer match) and [`Wire`], which carries a
//! feed_msgs message where ros2-client's action types want their `Message` trait.

use crate::qos::profile;
use feed_msgs::topics;
use feed_msgs::RosMessage;
use ros2_client::action::{ActionClientQosPolicies, ActionServerQosPolicies};
use ros2_client::Message;
use serde::{Deserialize, Serialize};

/// A feed_msgs message as ros2-client's action server and client take it: the same CDR.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);
impl<T: RosMessage + Clone> Message for Wire<T> {}

/// The server side's QoS: rcl_action's defaults.
pub fn server_qos() -> ActionServerQosPolicies {
    ActionServerQosPolicies {
        goal_service: profile(topics::ACTION_SERVICE_QOS),
        result_service: profile(topics::ACTION_SERVICE_QOS),
        cancel_service: profile(topics::ACTION_SERVICE_QOS),
        feedback_publisher: profile(topics::ACTION_FEEDBACK_QOS),
        status_publisher: profile(topics::ACTION_STATUS_QOS),
    }
}

/// The client side's QoS: the same as the server's, so every pair matches.
pub fn client_qos() -> ActionClientQosPolicies {
    ActionClientQosPolicies {
        goal_service: profile(topics::ACTION_SERVICE_QOS),
        result_service: profile(topics::ACTION_SERVICE_QOS),
        cancel_service: profile(topics::ACTION_SERVICE_QOS),
        feedback_subscription: profile(topics::ACTION_FEEDBACK_QOS),
        status_subscription: profile(topics::ACTION_STATUS_QOS),
    }
}
