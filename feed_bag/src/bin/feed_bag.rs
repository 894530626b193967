//! `feed_bag info BAG` and `feed_bag repair BAG`: inspect and fix bags without ROS installed.
use clap::{Parser, Subcommand};
use feed_bag::{repair, BagReader};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "feed_bag", version, about = "Inspect and repair rosbag2 MCAP bags without ROS")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Files, duration, message counts and topics, as `ros2 bag info` prints them.
    Info {
        /// A bag directory or a .mcap file.
        bag: PathBuf,
    },
    /// Rewrite torn files (a killed recorder) into valid, indexed ones and regenerate metadata.yaml.
    Repair {
        /// A bag directory or a .mcap file.
        bag: PathBuf,
    },
}

fn main() -> ExitCode {
    // Usage errors exit 2, --help 0 (clap's convention, as before).
    let cli = Cli::parse();
    let (name, result) = match &cli.command {
        Command::Info { bag } => ("info", info(bag)),
        Command::Repair { bag } => ("repair", run_repair(bag)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("feed_bag {name}: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run_repair(bag: &Path) -> Result<(), feed_bag::BagError> {
    let report = repair(bag)?;
    if report.nothing_to_do() {
        println!("{}: intact, nothing to repair ({} messages)", bag.display(), report.message_count);
        return Ok(());
    }
    for f in &report.repaired_files {
        println!(
            "repaired {}: {} messages kept, {} -> {} bytes (was: {})",
            f.path.display(),
            f.messages_recovered,
            f.bytes_before,
            f.bytes_after,
            f.tear
        );
    }
    if report.metadata_written {
        println!("wrote {}", bag.join("metadata.yaml").display());
    }
    println!("{} messages in the bag", report.message_count);
    Ok(())
}

fn info(bag: &Path) -> Result<(), feed_bag::BagError> {
    let r = BagReader::open(bag)?;
    let files = r.files();
    let size: u64 = files.iter().map(|f| f.size_bytes).sum();
    let start = files.iter().filter_map(|f| f.start_ns).min();
    let end = files.iter().filter_map(|f| f.end_ns).max();
    let pad = "                   ";
    for (i, f) in files.iter().enumerate() {
        let label = if i == 0 { "Files:" } else { "" };
        println!("{label:<19}{}", f.relative_path);
    }
    println!("{:<19}{}", "Bag size:", human_size(size));
    println!("{:<19}mcap", "Storage id:");
    if let Some(m) = r.metadata() {
        println!("{:<19}{}", "ROS Distro:", m.ros_distro);
    }
    let dur = match (start, end) {
        (Some(s), Some(e)) => e - s,
        _ => 0,
    };
    println!("{:<19}{}.{:09}s", "Duration:", dur / 1_000_000_000, dur % 1_000_000_000);
    if let (Some(s), Some(e)) = (start, end) {
        println!("{:<19}{} ({})", "Start:", date(s), secs(s));
        println!("{:<19}{} ({})", "End:", date(e), secs(e));
    }
    println!("{:<19}{}", "Messages:", r.message_count());
    if r.topics().is_empty() {
        println!("Topic information:");
    }
    for (i, t) in r.topics().iter().enumerate() {
        let label = if i == 0 { "Topic information: " } else { pad };
        println!(
            "{label}Topic: {} | Type: {} | Count: {} | Serialization Format: cdr",
            t.name, t.type_name, t.message_count
        );
    }
    for f in files.iter().filter(|f| !f.intact) {
        println!(
            "Torn file:         {} ({}); run `feed_bag repair {}`",
            f.relative_path,
            f.tear.as_deref().unwrap_or("no summary"),
            bag.display()
        );
    }
    Ok(())
}

fn secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn human_size(b: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u < UNITS.len() - 1 {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 { format!("{b} B") } else { format!("{v:.1} {}", UNITS[u]) }
}

/// UTC date like `ros2 bag info` prints it (it uses local time; UTC avoids a tz database).
fn date(ns: u64) -> String {
    let s = ns / 1_000_000_000;
    let (days, rem) = ((s / 86_400) as i64, s % 86_400);
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    const MONTHS: [&str; 12] = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    format!(
        "{} {:02} {} {:02}:{:02}:{:02}.{:09} UTC",
        MONTHS[(m - 1) as usize],
        d,
        y,
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        ns % 1_000_000_000
    )
}
