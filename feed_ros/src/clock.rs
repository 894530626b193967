//! ROS time: the system clock, or the last /clock message when `use_sim_time` is true.
//!
//! ros2-client's own sim time subscribes /clock with the wrong type (builtin_interfaces/Time),
//! so the shell subscribes `rosgraph_msgs/msg/Clock` itself and feeds a [`NodeClock`]. Times are
//! feed_msgs' `builtin_interfaces/msg/Time`, the workspace's one; [`to_ros2_client`] converts where
//! ros2-client's own messages (/rosout, /parameter_events) want its type.

use feed_msgs::builtin_interfaces::Time;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// ros2-client's wire-identical `Time`, for its own message structs.
pub(crate) fn to_ros2_client(t: Time) -> ros2_client::builtin_interfaces::Time {
    ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
}

/// The system clock as ROS time (before the epoch: the epoch).
pub(crate) fn system_now() -> Time {
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    Time::from_nanos(i64::try_from(nanos).unwrap_or(i64::MAX))
}

const NO_CLOCK: i64 = i64::MIN;

#[derive(Debug)]
struct Inner {
    use_sim_time: AtomicBool,
    sim_nanos: AtomicI64,
    notify: tokio::sync::Notify,
}

/// A cheap, cloneable clock shared by the node's tasks. Without `use_sim_time` it is the system
/// clock; with it, the stamp of the last /clock message (zero before the first one, as rclcpp).
#[derive(Clone, Debug)]
pub struct NodeClock {
    inner: Arc<Inner>,
}

impl NodeClock {
    pub fn new(use_sim_time: bool) -> NodeClock {
        NodeClock {
            inner: Arc::new(Inner {
                use_sim_time: AtomicBool::new(use_sim_time),
                sim_nanos: AtomicI64::new(NO_CLOCK),
                notify: tokio::sync::Notify::new(),
            }),
        }
    }

    pub fn use_sim_time(&self) -> bool {
        self.inner.use_sim_time.load(Ordering::Acquire)
    }

    pub(crate) fn set_use_sim_time(&self, on: bool) {
        self.inner.use_sim_time.store(on, Ordering::Release);
        self.inner.notify.notify_waiters();
    }

    /// Records a /clock message (the shell's /clock subscription calls this).
    pub fn update_sim_time(&self, t: Time) {
        self.inner.sim_nanos.store(t.to_nanos(), Ordering::Release);
        self.inner.notify.notify_waiters();
    }

    /// The last /clock time received, if any.
    pub fn sim_time(&self) -> Option<Time> {
        match self.inner.sim_nanos.load(Ordering::Acquire) {
            NO_CLOCK => None,
            n => Some(Time::from_nanos(n)),
        }
    }

    /// ROS time now.
    pub fn now(&self) -> Time {
        if self.use_sim_time() {
            self.sim_time().unwrap_or(Time::ZERO)
        } else {
            system_now()
        }
    }

    /// [`NodeClock::now`] in seconds.
    pub fn now_secs(&self) -> f64 {
        self.now().to_nanos() as f64 * 1e-9
    }

    /// Waits until the clock is usable: at once for the system clock, until the first /clock
    /// message with sim time. `false` on timeout.
    pub async fn wait_until_valid(&self, timeout: Duration) -> bool {
        let wait = async {
            loop {
                let notified = self.inner.notify.notified();
                if !self.use_sim_time() || self.sim_time().is_some() {
                    return;
                }
                notified.await;
            }
        };
        tokio::time::timeout(timeout, wait).await.is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_time_follows_clock_messages() {
        let c = NodeClock::new(true);
        assert_eq!(c.now(), Time::ZERO);
        c.update_sim_time(Time::new(5, 500));
        assert_eq!(c.now(), Time::new(5, 500));
        c.set_use_sim_time(false);
        assert!(c.now().to_nanos() > Time::new(1_700_000_000, 0).to_nanos());
    }

    #[tokio::test]
    async fn waiting_for_the_first_clock_message() {
        let c = NodeClock::new(true);
        assert!(!c.wait_until_valid(Duration::from_millis(20)).await);
        let c2 = c.clone();
        let t = tokio::spawn(async move { c2.wait_until_valid(Duration::from_secs(5)).await });
        tokio::task::yield_now().await;
        c.update_sim_time(Time::new(1, 0));
        assert!(t.await.unwrap());
        assert!(NodeClock::new(false).wait_until_valid(Duration::ZERO).await);
    }
}
