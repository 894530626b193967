//! feed_ros: the thin ROS 2 shell every feed node shares, on ros2-client (RustDDS) and tokio.
//!
//! A node binary is `main` → [`NodeShell::start`] → its own loop:
//!
//! ```no_run
//! # use feed_params::{ParamSet, ParamTable};
//! # static TABLE: ParamTable = ParamTable { node: "demo", params: &[] };
//! # fn build(p: &ParamSet) -> Result<(), String> { Ok(()) }
//! #[tokio::main]
//! async fn main() {
//!     let mut shell = feed_ros::NodeShell::start(&TABLE, std::env::args(), build)
//!         .unwrap_or_else(|e| e.exit()); // bad arguments or parameters: message, exit code 2
//!     let shutdown = feed_ros::shutdown_signal().expect("signal handlers");
//!     let mut updates = shell.param_updates();
//!     tokio::pin!(shutdown);
//!     loop {
//!         tokio::select! {
//!             _ = &mut shutdown => break,
//!             Ok(()) = updates.changed() => { let _new: ParamSet = updates.borrow_and_update().clone(); }
//!         }
//!     }
//!     shell.shutdown().await; // peers see the node leave before the process exits
//! }
//! ```
//!
//! What the shell does for every node: `--ros-args` (`-p`, `--params-file`, `-r` remaps including
//! `__node`/`__ns`, `--log-level`), ROS_DOMAIN_ID, the six parameter services served from the
//! node's `ParamTable` (descriptions, ranges, read-only, rejection reasons), /parameter_events,
//! `use_sim_time` with /clock, ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS, `cpu_affinity` / `thread_priority`
//! when the table has them, topic name resolution, QoS profiles matching rclpy, /rosout
//! logging (also of ros2-client and RustDDS, through the `log` crate), SIGINT/SIGTERM, and
//! [`NodeShell::shutdown`], which leaves the ROS graph announced.

pub mod action;
pub mod clock;
pub mod discovery;
mod error;
pub mod exit;
pub mod logging;
pub mod names;
mod params;
pub mod qos;
pub mod replies;
pub mod scheduling;
mod shell;
mod signal;
mod topic;

pub use clock::NodeClock;
pub use discovery::DiscoveryRange;
pub use error::{NameError, ShellError, StartError};
pub use logging::{Level, Logger};
pub use names::{NodeIdentity, Remap};
pub use params::{descriptor, CommitGate};
pub use shell::{domain_id_from_env, NodeShell};
pub use signal::{shutdown_signal, Signal};

/// Re-exported so node crates need no direct dependency for the common types.
pub use ros2_client;
/// The workspace's one `builtin_interfaces/msg/Time` and `rosgraph_msgs/msg/Clock` (feed_msgs').
pub use feed_msgs::builtin_interfaces::Time;
pub use feed_msgs::rosgraph_msgs::Clock;
pub use ros2_client::{Publisher, QosProfile, Subscription};
