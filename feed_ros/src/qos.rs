//! The QoS profiles the feed nodes use.
//!
//! rclpy's default on the other side is reliable, keep-last 10, volatile: [`reliable`] matches it
//! in both directions. A [`best_effort`] publisher does NOT match a reliable subscriber (DDS
//! rule); a best-effort subscription matches both kinds of publisher.

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;

/// Reliable, keep-last `depth`, volatile. A publish never blocks: when the reliable send window
/// (8192 unacknowledged samples in RustDDS) is full, `publish` fails at once with `WouldBlock`
/// instead of stalling the caller for ros2-client's default 100 ms.
pub fn reliable_depth(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::Fail })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Reliable, keep-last 10, volatile: rclpy's default (`QoSProfile(depth=10)`).
pub fn reliable() -> QosProfile {
    reliable_depth(10)
}

/// Best-effort, keep-last 10, volatile.
pub fn best_effort() -> QosProfile {
    QosProfile::subscription_default().reliability_best_effort().history(History::KeepLast { depth: 10 })
}

/// The subscription of a loop's per-period input (the controller's samples, the plant's commands),
/// as rclcpp's SensorDataQoS: best-effort, so it matches reliable and best-effort publishers alike.
/// A sample repaired by a reliable retransmission would come after the next one anyway; what
/// reliability costs is an ACKNACK answering every heartbeat, one more datagram and wake-up per
/// message on the loop's critical path. A lost sample shows as a missed cycle in real time and is
/// re-sent by the lockstep plant.
pub fn loop_input() -> QosProfile {
    best_effort()
}

/// What rclpy/rclcpp's time source subscribes /clock with: best-effort, keep-last 1. A /clock
/// publisher should use [`reliable_depth`]`(1)` (matches best-effort and reliable subscribers).
pub fn clock() -> QosProfile {
    QosProfile::subscription_default().reliability_best_effort().history(History::KeepLast { depth: 1 })
}
