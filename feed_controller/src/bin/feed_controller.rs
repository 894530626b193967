//! `feed_controller`: the controller as a ROS 2 node (see `feed_controller::node`).
//!
//! `feed_controller --ros-args -p controller:=mrac -p reference.waveform:=sine -p reference.amplitude:=0.05 -p reference.frequency:=2.0`

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let code = feed_controller::node::run(std::env::args()).await;
    std::process::exit(code);
}
