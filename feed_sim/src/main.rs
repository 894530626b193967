//! feed_sim: the controller and the plant closed in one process, no DDS (see INTERFACE.md).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use feed_sim::{run, SimArgs, SimSetup};

/// The feed axis closed loop offline: the same controller and plant code as the ROS 2 nodes,
/// deterministic and fast.
#[derive(Parser, Debug)]
#[command(name = "feed_sim", version)]
struct Cli {
    /// ROS 2 params file (sections feed_controller, feed_plant_sim); applied after the paper's
    /// design (launch_scripts/params/paper.yaml), in order.
    #[arg(long = "params-file", value_name = "FILE")]
    params_files: Vec<PathBuf>,
    /// Override one parameter: NODE.NAME=VALUE, e.g. feed_plant_sim.friction.coulomb=0.
    #[arg(long = "set", value_name = "NODE.NAME=VALUE")]
    sets: Vec<String>,
    /// Change a parameter during the run: SECONDS:NODE.NAME=VALUE, e.g. 10:feed_controller.controller=mrac.
    #[arg(long = "at", value_name = "SECONDS:NODE.NAME=VALUE")]
    at: Vec<String>,
    /// The reference as `ros2 topic pub` takes a ReferenceProfile, e.g.
    /// "{waveform: sine, amplitude: 0.05, frequency: 2.0}" (the default: the paper's experiment).
    #[arg(long, value_name = "YAML")]
    reference: Option<String>,
    /// Run one drill cycle, the goal as `ros2 action send_goal` takes it, e.g.
    /// "{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}";
    /// the run ends with the cycle and the summary gets a `cycle` object with its result.
    #[arg(long, value_name = "YAML")]
    cycle: Option<String>,
    /// With --cycle: the goal arrives after the sample of this simulated time (default 0, the
    /// first sample), as a node's goal arrives between two cycles: the controller's log says
    /// after which sample it accepted a goal, so feed_sim can rerun a DDS lockstep cycle exactly.
    #[arg(long, value_name = "SECONDS")]
    cycle_after: Option<f64>,
    /// Replay a real-time DDS run's command timing: feed_plant_sim's `delay_trace_file` (which command each period applied and from when), from the sample its first command answered, instead of command_delay_s.
    #[arg(long = "delay-trace", value_name = "FILE.json")]
    delay_trace: Option<PathBuf>,
    /// With --delay-trace: close the loop at the sample with this stamp [ns], the controller's first (its first ControllerState's stamp in the run's bag), instead of the sample its first applied command answered: for a run whose first answers never reached the drive.
    #[arg(long = "delay-trace-from", value_name = "STAMP_NS", requires = "delay_trace")]
    delay_trace_from: Option<i64>,
    /// Simulated time [s] (default 20; with --cycle the most the cycle may take, default 600).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Write the summary JSON here.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Record the run as a rosbag2 MCAP bag in this directory (the topics a DDS run has).
    #[arg(long, value_name = "DIR")]
    bag: Option<PathBuf>,
    /// Plot reference, position, errors, command and θ to this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let args = SimArgs {
        params_files: cli.params_files,
        sets: cli.sets,
        at: cli.at,
        reference_yaml: cli.reference,
        duration_s: cli.duration,
        cycle_yaml: cli.cycle,
        cycle_after_s: cli.cycle_after,
        delay_trace: cli.delay_trace,
        delay_trace_from_ns: cli.delay_trace_from,
    };
    let setup = match SimSetup::from_args(&args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("feed_sim: {e}");
            return ExitCode::from(2);
        }
    };
    let mut recorder = match cli.bag.as_deref().map(|dir| feed_sim::bag::SimRecorder::create(dir, &setup)).transpose() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("feed_sim: {e}");
            return ExitCode::from(1);
        }
    };
    let mut bag_error = None;
    let result = run(&setup, |record| {
        if let Some(rec) = recorder.as_mut() {
            if bag_error.is_none() {
                bag_error = rec.record(record).err();
            }
        }
    });
    let sim = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("feed_sim: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(e) = bag_error {
        eprintln!("feed_sim: recording failed: {e}");
        return ExitCode::from(1);
    }
    if let Some(rec) = recorder {
        match rec.finish() {
            Ok(dir) => println!("bag: {}", dir.display()),
            Err(e) => {
                eprintln!("feed_sim: finishing the bag failed: {e}");
                return ExitCode::from(1);
            }
        }
    }
    // A closed pipe (feed_sim | head) is no error of the run.
    let _ = write!(std::io::stdout(), "{}", sim.summary.table());
    let json = match serde_json::to_string_pretty(&sim.summary) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("feed_sim: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(path) = &cli.summary {
        if let Err(e) = std::fs::write(path, format!("{json}\n")) {
            eprintln!("feed_sim: cannot write {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    if let Some(path) = &cli.plot {
        let title = format!("feed_sim: {} ({})", sim.summary.controller, sim.summary.mrac_structure);
        if let Err(e) = feed_report::plot_png(&sim.series, path, &title) {
            eprintln!("feed_sim: plot failed: {e}");
            return ExitCode::from(1);
        }
        println!("plot: {}", path.display());
    }
    ExitCode::SUCCESS
}
