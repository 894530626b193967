//! `feed_plant_sim`: the identified feed-axis plant as a ROS 2 node (see `feed_plant_sim::node`).
//!
//! ```text
//! feed_plant_sim --ros-args -p mode:=lockstep -p duration_s:=5 -p stats_file:=/tmp/plant.json
//! ```
//! Exit codes: 0 after a clean stop (duration reached, SIGINT, SIGTERM), 2 for bad arguments or
//! parameters, 1 for middleware or I/O failures.

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let code = feed_plant_sim::node::run(std::env::args()).await;
    std::process::exit(code);
}
