//! `feed_recorder`: records the feed topics into a rosbag2-compatible MCAP bag until SIGINT or
//! SIGTERM. See `feed_bag::recorder` for the parameters and the behaviour.
//!
//! `feed_recorder [--ros-args -p topics:=feed/joint_states,feed/command -p output:=bags/run1]`
use std::process::ExitCode;

fn main() -> ExitCode {
    // One thread for the receive tasks is plenty at a few kHz; RustDDS and the bag writer run
    // on threads of their own.
    let runtime = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: cannot start the tokio runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(feed_bag::recorder::run(std::env::args())) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
