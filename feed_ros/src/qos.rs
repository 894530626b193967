//! The QoS profiles the feed nodes use: [`profile`] turns the interface's plain-data QoS
//! (`feed_msgs::topics::Qos`, one per topic and side) into ros2-client's.
//!
//! rclpy's default on the other side is reliable, keep-last 10, volatile: [`reliable`] matches it
//! in both directions. A [`best_effort`] publisher does NOT match a reliable subscriber (DDS
//! rule); a best-effort subscription matches both kinds of publisher.

use feed_msgs::topics::{self, Qos};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

/// ros2-client's profile for `q`. A reliable publish never blocks: when the reliable send window
/// (8192 unacknowledged samples in RustDDS) is full, `publish` fails at once with `WouldBlock`
/// instead of stalling the caller for ros2-client's default 100 ms.
pub fn profile(q: Qos) -> QosProfile {
    let reliability = match q.reliability {
        topics::Reliability::Reliable => Reliability::Reliable { when_full: WhenFull::Fail },
        topics::Reliability::BestEffort => Reliability::BestEffort,
    };
    let durability = match q.durability {
        topics::Durability::Volatile => Durability::Volatile,
        topics::Durability::TransientLocal => Durability::TransientLocal,
    };
    QosProfile::subscription_default()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast { depth: q.depth as usize })
        .lifespan(q.lifespan)
}

/// Reliable, keep-last `depth`, volatile (never blocking, as [`profile`]).
pub fn reliable_depth(depth: usize) -> QosProfile {
    profile(Qos::reliable(depth as u32))
}

/// Reliable, keep-last 10, volatile: rclpy's default (`QoSProfile(depth=10)`).
pub fn reliable() -> QosProfile {
    reliable_depth(10)
}

/// Best-effort, keep-last 10, volatile.
pub fn best_effort() -> QosProfile {
    profile(Qos::best_effort(10))
}

/// What rclpy/rclcpp's time source subscribes /clock with: best-effort, keep-last 1
/// (`feed_msgs::topics::CLOCK`'s subscriber side).
pub fn clock() -> QosProfile {
    profile(topics::CLOCK.subscriber_qos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profiles the nodes used before the interface described them as data, built as then.
    #[test]
    fn profiles_are_the_ones_the_nodes_always_used() {
        let reliable = |depth| {
            QosProfile::publisher_default()
                .reliability(Reliability::Reliable { when_full: WhenFull::Fail })
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth })
        };
        assert_eq!(reliable_depth(1000), reliable(1000));
        assert_eq!(profile(topics::COMMAND.publisher_qos), reliable(10));
        let best_effort = QosProfile::subscription_default().reliability_best_effort().history(History::KeepLast { depth: 10 });
        assert_eq!(profile(topics::COMMAND.subscriber_qos), best_effort);
        assert_eq!(profile(topics::JOINT_STATES.subscriber_qos), best_effort);
        assert_eq!(profile(topics::SETPOINT.subscriber_qos), reliable(10));
        assert_eq!(clock(), QosProfile::subscription_default().reliability_best_effort().history(History::KeepLast { depth: 1 }));
        assert_eq!(profile(topics::CLOCK.publisher_qos), reliable(1));
        let rosout = profile(topics::ROSOUT.publisher_qos);
        assert_eq!((rosout.durability, rosout.lifespan), (Durability::TransientLocal, Some(std::time::Duration::from_secs(10))));
    }
}
