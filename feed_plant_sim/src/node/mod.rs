//! The `feed_plant_sim` ROS 2 node (feature `node`): a thin shell around [`crate::Plant`].
//!
//! Every feed node is laid out the same way (`feed_controller::node`, `feed_bag::node` too):
//! - [`run`] (this file): start the shell from the parameter table, build the configuration,
//!   create the endpoints, run the loop, stop cleanly; the binary only calls it.
//! - [`params`]: the whole-set check ([`PlantConfig::from_params`], the table is [`crate::PARAMS`])
//!   and the node's own [`Settings`]. Accepted run-time changes reach the plant between two
//!   periods through [`Plant::reconfigure`].
//! - [`authority`]: which commands may drive the axis (range, publisher, stamp, order).
//! - [`io`]: the endpoints on `feed_msgs::topics` (publishes `feed/joint_states`, subscribes
//!   `feed/command` best-effort) and the messages; in lockstep mode also `/clock`.
//! - the loop, one per `mode`:
//!   - [`realtime`]: the plant steps in its own thread at absolute CLOCK_MONOTONIC deadlines;
//!     the subscription task hands the latest command over through a lock-free [`slot`].
//!   - [`lockstep`]: simulated time from 0; sample k is stamped k·period_ns, the plant steps
//!     when the command carrying that stamp arrives, in the order `feed_sim` uses (bit-identical
//!     runs).
//!
//! At exit (duration reached, SIGINT or SIGTERM) the node logs its [`stats::RunStats`] and
//! writes them to `stats_file`.

pub mod authority;
pub mod io;
pub mod lockstep;
pub mod params;
pub mod realtime;
pub mod slot;
pub mod stats;

pub use authority::{Admitted, CommandAuthority, Refusal, Refusals};
pub use io::{joint_state, Endpoints};
pub(crate) use io::{log_refusal, warn_second_publisher};
pub(crate) use params::config_of;
pub use params::{period_ns, Settings};

use crate::{Plant, PlantConfig, PlantMode, PARAMS};
use feed_ros::{exit, Logger, NodeShell};
use tokio::sync::watch;

/// Resolves at SIGINT/SIGTERM: a watch channel every loop can select on.
fn stop_channel(log: &Logger) -> std::io::Result<watch::Receiver<bool>> {
    let signal = feed_ros::shutdown_signal()?;
    let (tx, rx) = watch::channel(false);
    let log = log.clone();
    tokio::spawn(async move {
        let s = signal.await;
        log.info(&format!("{s:?}: stopping"));
        let _ = tx.send(true);
        // Keep the sender alive so receivers never see a closed channel as a stop.
        std::future::pending::<()>().await;
    });
    Ok(rx)
}

/// Runs the node with `argv` (program name first) and returns the process exit code.
/// Must be called inside a multi-threaded tokio runtime.
pub async fn run(argv: impl IntoIterator<Item = String>) -> i32 {
    let mut shell = match NodeShell::start(&PARAMS, argv, params::validate) {
        Ok(s) => s,
        Err(e) => return e.report(),
    };
    let log = shell.logger();
    if !shell.rest_args().is_empty() {
        log.error(&format!(
            "unexpected arguments {:?}: feed_plant_sim takes only ROS arguments after --ros-args",
            shell.rest_args()
        ));
        return exit::USAGE;
    }
    let params = shell.params();
    let (config, settings): (PlantConfig, Settings) = match config_of(&params) {
        Ok(c) => (c, Settings::from_params(&params)),
        Err(e) => {
            log.error(&format!("invalid configuration: {e}"));
            return exit::USAGE;
        }
    };
    let plant = match Plant::new(&config) {
        Ok(p) => p,
        Err(e) => {
            log.error(&format!("cannot build the plant: {e}"));
            return exit::USAGE;
        }
    };
    let stop = match stop_channel(&log) {
        Ok(s) => s,
        Err(e) => {
            log.error(&format!("cannot install signal handlers: {e}"));
            return exit::FAILURE;
        }
    };
    let endpoints = match Endpoints::create(&mut shell) {
        Ok(e) => e,
        Err(e) => {
            log.error(&e);
            return exit::FAILURE;
        }
    };
    let result = match config.mode {
        PlantMode::Realtime => realtime::run(&shell, endpoints, plant, &settings, stop).await,
        PlantMode::Lockstep => lockstep::run(&mut shell, endpoints, plant, &settings, stop).await,
    };
    shell.shutdown().await;
    let stats = match result {
        Ok(s) => s,
        Err(e) => {
            log.error(&e);
            return exit::FAILURE;
        }
    };
    finish(&log, &settings, &stats)
}

/// Logs the final stats (rosout/stderr and stdout as JSON) and writes the stats file.
fn finish(log: &Logger, settings: &Settings, stats: &stats::RunStats) -> i32 {
    log.info(&stats.log_line());
    let json = stats.to_json();
    println!("{json}");
    if !settings.stats_file.is_empty() {
        if let Err(e) = std::fs::write(&settings.stats_file, format!("{json}\n")) {
            log.error(&format!("cannot write stats_file '{}': {e}", settings.stats_file));
            return exit::FAILURE;
        }
    }
    exit::OK
}
