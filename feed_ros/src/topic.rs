//! Endpoints on the interface's topics (`feed_msgs::topics`): name, message type and QoS come
//! from the topic, so a node cannot pair a name with the wrong type or profile.

use crate::error::ShellError;
use crate::qos;
use crate::shell::NodeShell;
use feed_msgs::topics::Topic;
use feed_msgs::RosMessage;
use ros2_client::{Publisher, Subscription};

impl NodeShell {
    /// A publisher on `topic` (resolved in the node's namespace, remaps applied) with the QoS its
    /// publisher offers.
    pub fn advertise<M: RosMessage>(&mut self, topic: &Topic<M>) -> Result<Publisher<M>, ShellError> {
        let (package, ty) = topic.package_and_type();
        self.publisher(topic.name, package, ty, &qos::profile(topic.publisher_qos))
    }

    /// A subscription on `topic` with the QoS the interface gives its reader.
    pub fn subscribe<M: RosMessage + 'static>(&mut self, topic: &Topic<M>) -> Result<Subscription<M>, ShellError> {
        let (package, ty) = topic.package_and_type();
        self.subscription(topic.name, package, ty, &qos::profile(topic.subscriber_qos))
    }
}
