//! `feed_report BAG [--plot FILE.png] [--json FILE] [--window S]`: the metrics and plot of a
//! recorded run. The human table (mm) goes to stderr, the metrics JSON to stdout (and --json).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;
use feed_report::bag::{series_from_bag, BagRun};
use feed_report::{plot_png, Metrics, ReportError, DEFAULT_WINDOW_S};
use serde::Serialize;

#[derive(Parser, Debug)]
#[command(name = "feed_report", version, about = "Metrics and plot of a feed-axis run, from any bag of the project")]
struct Args {
    /// Bag directory or .mcap file.
    bag: PathBuf,
    /// Write the plot (1600x1200 PNG) here.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Write the metrics JSON here (it is printed to stdout as well).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Final window for the peak and RMS figures [s].
    #[arg(long, value_name = "S", default_value_t = DEFAULT_WINDOW_S)]
    window: f64,
    /// Namespace of the run when the bag holds several (e.g. /robot1).
    #[arg(long, value_name = "NS")]
    namespace: Option<String>,
    /// The drive's saturation limit, for the saturated time [V].
    #[arg(long, value_name = "V", default_value_t = 10.0)]
    command_limit: f64,
}

/// The JSON written: where it came from, then the metrics (INTERFACE.md's field names).
#[derive(Serialize)]
struct Report<'a> {
    bag: &'a Path,
    topic: &'a str,
    controller: &'a str,
    mrac_structure: &'a str,
    steps: usize,
    duration_s: f64,
    matched_commands: usize,
    unmatched_commands: usize,
    #[serde(flatten)]
    metrics: &'a Metrics,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("feed_report: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), ReportError> {
    let run = series_from_bag(&args.bag, args.namespace.as_deref(), args.command_limit)?;
    let metrics = Metrics::compute(&run.series, args.window)?;
    let json = report_json(args, &run, &metrics);
    eprintln!("{} ({}; controller {})", args.bag.display(), run.state_topic, run.controller);
    eprint!("{metrics}");
    if run.unmatched_commands > 0 {
        eprintln!("{} command(s) had no recorded joint_states of the same stamp (no latency for them)", run.unmatched_commands);
    }
    println!("{json}");
    if let Some(path) = &args.json {
        std::fs::write(path, format!("{json}\n")).map_err(|source| ReportError::Io { path: path.clone(), source })?;
    }
    if let Some(path) = &args.plot {
        let title = format!("{} — {}", args.bag.display(), run.state_topic);
        plot_png(&run.series, path, &title)?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(())
}

fn report_json(args: &Args, run: &BagRun, metrics: &Metrics) -> String {
    let report = Report {
        bag: &args.bag,
        topic: &run.state_topic,
        controller: &run.controller,
        mrac_structure: &run.mrac_structure,
        steps: run.series.len(),
        duration_s: run.series.end_s().unwrap_or(0.0),
        matched_commands: run.matched_commands,
        unmatched_commands: run.unmatched_commands,
        metrics,
    };
    serde_json::to_string_pretty(&report).expect("the report holds only plain numbers and strings")
}
