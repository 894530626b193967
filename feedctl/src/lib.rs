//! feedctl: a small ROS 2 command line for the feed axis on ros2-client (no ROS installation
//! needed). It talks DDS to nodes of any ROS 2 stack (ros2-client, rclpy/rclcpp on Fast DDS).
//!
//! `main` is [`run`]: parse, open a [`session::Session`], run the verb, map the error to an
//! exit code ([`error::exit`]).

pub mod cli;
pub mod commands;
pub mod drill;
pub mod error;
pub mod session;
pub mod stats;
pub mod value;

use clap::Parser;
use cli::{Cli, Command};
use error::{exit, Error};
use std::time::Duration;

/// Runs feedctl on `argv` (program name first) and returns the process exit code.
pub fn run(argv: impl IntoIterator<Item = std::ffi::OsString>) -> i32 {
    let cli = match Cli::try_parse_from(argv) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { exit::USAGE } else { exit::OK };
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            return exit::FAILED;
        }
    };
    let result = rt.block_on(execute(&cli));
    // Do not wait for DDS background threads.
    rt.shutdown_timeout(Duration::from_millis(100));
    match result {
        Ok(()) | Err(Error::OutputClosed) => exit::OK,
        Err(e) => {
            match &e {
                Error::Refused(msg) => eprintln!("{msg}"),
                other => eprintln!("error: {other}"),
            }
            e.exit_code()
        }
    }
}

async fn execute(cli: &Cli) -> Result<(), Error> {
    // Check what needs no DDS first, so usage errors never wait.
    match &cli.command {
        Command::Reference(a) => {
            commands::reference_message(a)?;
        }
        Command::Drill(a) => {
            drill::parse_goal(&a.goal)?;
        }
        _ => {}
    }
    let mut s = session::Session::open(&cli.namespace, Duration::from_secs_f64(cli.timeout))?;
    match &cli.command {
        Command::Reference(a) => commands::reference(&mut s, a).await,
        Command::Setpoint { position } => commands::setpoint(&mut s, *position).await,
        Command::Param(p) => commands::param(&mut s, p).await,
        Command::Echo(a) => commands::echo(&mut s, a).await,
        Command::Drill(a) => drill::drill(&mut s, a).await,
        Command::Status { window } => commands::status(&mut s, Duration::from_secs_f64(*window)).await,
    }
}
