//! `feed_recorder`: records the feed topics into a rosbag2-compatible MCAP bag until SIGINT or
//! SIGTERM. See `feed_bag::node` for the parameters and the behaviour.
//!
//! `feed_recorder [--ros-args -p topics:=feed/joint_states,feed/command -p output:=bags/run1]`

// One thread for the receive task is plenty at a few kHz; RustDDS and the bag writer run on
// threads of their own.
#[tokio::main(flavor = "current_thread")]
async fn main() {
    let code = feed_bag::node::run(std::env::args()).await;
    std::process::exit(code);
}
