//! Benchmark b): real time at 1 kHz over DDS, feed_plant_sim + feed_controller (pole placement,
//! paper sine): missed cycles and period (wake-up) jitter p50/p99/max, and the sample→command
//! latency, from the plant's stats_file. Targets: 0 missed, jitter p99 ≤ 100 µs.
//!
//! Three rows, one after the other:
//! - default: no pinning, normal scheduling, the plant sleeps to each deadline (spin_s 0);
//! - one CPU: both nodes on CPU 1 under SCHED_FIFO 50 (`cpu_affinity`, `thread_priority`), the plant
//!   spinning the last 0.1 ms before each deadline, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
//! - one CPU, own network: the same in a network namespace with loopback only
//!   (`feed_system_tests::network`; root and iproute2, else the row says it could not be made);
//! - one CPU, own network, a listener stopped: the same with a feed_recorder beside the loop
//!   (normal priority, unpinned) stopped for 1 s (SIGSTOP, SIGCONT) halfway: what a monitoring
//!   tool that stands still (starved, in a debugger) costs the loop;
//! - machine floor: the plant's own deadline loop (`feed_ros::scheduling::sleep_until`, same CPU,
//!   loop-thread priority 51 and spin) with no DDS and no work, in a child process: the cycles this machine loses
//!   by itself, counted as the plant counts them (a wake-up more than 0.9 period late cannot be
//!   answered in time; each whole period late is a period stepped blind). On a VM whose vCPU the
//!   host deschedules for milliseconds, no program reaches 0 missed; the floor says how far.
//!
//! `cargo bench -p feed_system_tests --bench dds_realtime [-- SECONDS]` (default 60 s per row).
//! Domains 217, 219, 221, 223.

use feed_ros::scheduling::{self, monotonic_ns, sleep_until};
use feed_system_tests::process::NodeProcess;
use feed_system_tests::stats::PlantStats;
use feed_system_tests::{rig, scratch_dir};
use std::time::Duration;

const PERIOD_NS: i64 = 1_000_000;
/// The plant waits this part of a period for the answer to its sample.
const ANSWER_WINDOW_NS: i64 = (PERIOD_NS as f64 * feed_plant_sim::ANSWER_WAIT_FRACTION) as i64;

struct Setup {
    name: &'static str,
    env: &'static [(&'static str, &'static str)],
    /// `-p` overrides of both nodes.
    both: &'static [(&'static str, &'static str)],
    spin_s: &'static str,
    own_network: bool,
    /// A feed_recorder beside the loop, stopped for 1 s halfway through.
    stopped_listener: bool,
}

const ONE_CPU: Setup = Setup {
    name: "one CPU",
    env: &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")],
    both: &[("cpu_affinity", "1"), ("thread_priority", "50")],
    spin_s: "0.0001",
    own_network: false,
    stopped_listener: false,
};
const SETUPS: [Setup; 4] = [
    Setup { name: "default", env: &[], both: &[], spin_s: "0", own_network: false, stopped_listener: false },
    ONE_CPU,
    Setup { name: "one CPU, own network", own_network: true, ..ONE_CPU },
    Setup { name: "… a listener stopped 1 s", own_network: true, stopped_listener: true, ..ONE_CPU },
];

/// How long the listener stands still.
const LISTENER_STOP: Duration = Duration::from_secs(1);

/// cycles, missed, jitter p50/p99/max [s], latency p50/p99/max [s] (none for the floor).
struct Row {
    cycles: u64,
    missed: u64,
    jitter: [f64; 3],
    latency: Option<[f64; 3]>,
}

fn run_loop(domain: u16, dir: &std::path::Path, seconds: f64, setup: &Setup) -> Row {
    let label = setup.name.replace([' ', ','], "_");
    let network = setup.own_network.then(|| {
        feed_system_tests::network::PrivateNetwork::create(&format!("feed_bench_{domain}_{}", std::process::id())).unwrap_or_else(|e| panic!("{}: {e}", setup.name))
    });
    let stats_path = dir.join(format!("{label}_stats.json"));
    let (d, s) = (seconds.to_string(), stats_path.display().to_string());
    let start = |exe: &str, extra: &[(&str, &str)]| {
        let mut overrides: Vec<(&str, &str)> = setup.both.to_vec();
        overrides.extend_from_slice(extra);
        let path = feed_system_tests::bins::require(exe);
        let (name, args) = (format!("{label}_{exe}"), rig::ros_args(&overrides));
        match &network {
            Some(n) => NodeProcess::start_in(n, &path, &name, domain, &args, dir, setup.env),
            None => NodeProcess::start_with_env(&path, &name, domain, &args, dir, setup.env),
        }
    };
    let mut controller = start("feed_controller", rig::PAPER_SINE_PARAMS);
    // The listener at the normal scheduler's priority, on any CPU, as a user's tool runs.
    let mut listener = setup.stopped_listener.then(|| {
        let (path, bag) = (feed_system_tests::bins::require("feed_recorder"), dir.join(format!("{label}_bag")));
        let args = vec!["--ros-args".into(), "-p".into(), format!("output:={}", bag.display())];
        let name = format!("{label}_feed_recorder");
        match &network {
            Some(n) => NodeProcess::start_in(n, &path, &name, domain, &args, dir, setup.env),
            None => NodeProcess::start_with_env(&path, &name, domain, &args, dir, setup.env),
        }
    });
    let pause = listener.as_ref().and_then(NodeProcess::pid).map(|pid| {
        let half = Duration::from_secs_f64(seconds / 2.0);
        std::thread::spawn(move || {
            // The experiment's own schedule: halfway through the run, stopped, then continued.
            std::thread::sleep(half);
            // SAFETY: kill(2) on the listener's pid, which this process started and still holds.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGSTOP) };
            std::thread::sleep(LISTENER_STOP);
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGCONT) };
        })
    });
    let mut plant = start(
        "feed_plant_sim",
        &[("mode", "realtime"), ("rate_hz", "1000.0"), ("duration_s", &d), ("stats_file", &s), ("spin_s", setup.spin_s)],
    );
    let status = plant
        .wait_exit(Duration::from_secs_f64(seconds + 120.0))
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();
    if let Some(p) = pause {
        p.join().expect("the listener's pause");
    }
    if let Some(l) = listener.as_mut() {
        let _ = l.interrupt(Duration::from_secs(10));
    }
    let st = PlantStats::read(&stats_path).unwrap();
    let j = st.jitter_s.expect("realtime stats carry jitter");
    let l = st.latency_s.expect("the plant measured no latency");
    Row { cycles: st.cycles, missed: st.missed_cycles, jitter: [j.p50, j.p99, j.max], latency: Some([l.p50, l.p99, l.max]) }
}

/// In the child process: the bare deadline loop. Prints `FLOOR cycles missed p50 p99 max` (ns).
fn machine_floor(seconds: f64, cpu: usize, priority: i32, spin_ns: i64) {
    let applied = scheduling::apply(Some(cpu), Some(priority)).expect("cpu_affinity");
    if let Some(reason) = applied.priority_refused {
        eprintln!("machine floor: SCHED_FIFO refused ({reason}), measuring under the normal scheduler");
    }
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument and affects only this thread.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    let n = (seconds * 1e9 / PERIOD_NS as f64) as i64;
    let mut late = Vec::with_capacity(n as usize);
    let (mut missed, t0) = (0u64, monotonic_ns());
    let mut k = 0;
    while k < n {
        k += 1;
        let deadline = t0 + k * PERIOD_NS;
        let l = sleep_until(deadline, spin_ns) - deadline;
        late.push(l);
        // As the plant counts: each whole period overslept is stepped blind, and a sample published
        // more than the answer window late cannot be answered in time.
        let behind = l / PERIOD_NS;
        missed += behind as u64 + u64::from(l % PERIOD_NS > ANSWER_WINDOW_NS);
        k += behind;
    }
    late.sort_unstable();
    let q = |p: f64| late[((late.len() - 1) as f64 * p) as usize];
    println!("FLOOR {k} {missed} {} {} {}", q(0.5), q(0.99), late[late.len() - 1]);
}

fn run_floor(dir: &std::path::Path, seconds: f64) -> Row {
    let spin_ns = (ONE_CPU.spin_s.parse::<f64>().unwrap() * 1e9) as i64;
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["machine-floor", &seconds.to_string(), "1", "51", &spin_ns.to_string()])
        .output()
        .expect("machine floor child");
    let text = String::from_utf8_lossy(&out.stdout);
    std::fs::write(dir.join("machine_floor.log"), format!("{text}{}", String::from_utf8_lossy(&out.stderr))).ok();
    let line = text.lines().find(|l| l.starts_with("FLOOR ")).unwrap_or_else(|| panic!("machine floor printed no result:\n{text}"));
    let v: Vec<i64> = line.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
    Row { cycles: v[0] as u64, missed: v[1] as u64, jitter: [v[2] as f64 * 1e-9, v[3] as f64 * 1e-9, v[4] as f64 * 1e-9], latency: None }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    if args.first().map(String::as_str) == Some("machine-floor") {
        let num = |i: usize| args[i].parse::<f64>().expect("machine-floor SECONDS CPU PRIORITY SPIN_NS");
        return machine_floor(num(1), num(2) as usize, num(3) as i32, num(4) as i64);
    }
    let seconds: f64 = args.first().map_or(60.0, |a| a.parse().expect("SECONDS"));
    let dir = scratch_dir("bench_dds_realtime");
    println!("dds_realtime: feed_plant_sim realtime 1 kHz + feed_controller over DDS, {seconds} s per row");
    let mut rows = Vec::new();
    for (i, setup) in SETUPS.iter().enumerate() {
        rows.push((setup.name, run_loop(217 + 2 * i as u16, &dir, seconds, setup)));
    }
    rows.push(("machine floor", run_floor(&dir, seconds)));

    let us = |x: f64| format!("{:.1}", x * 1e6);
    println!("\n| setup                | cycles | missed | jitter p50 µs | jitter p99 µs | jitter max µs | latency p50 µs | latency p99 µs | latency max µs |");
    println!("|----------------------|--------|--------|---------------|---------------|---------------|----------------|----------------|----------------|");
    for (name, r) in &rows {
        let lat = r.latency.map_or(["-".to_string(), "-".to_string(), "-".to_string()], |l| l.map(us));
        println!(
            "| {name:<20} | {:>6} | {:>6} | {:>13} | {:>13} | {:>13} | {:>14} | {:>14} | {:>14} |",
            r.cycles, r.missed, us(r.jitter[0]), us(r.jitter[1]), us(r.jitter[2]), lat[0], lat[1], lat[2]
        );
    }
    let verdict = |ok: bool| if ok { "meets" } else { "MISSES" };
    let floor = &rows[4].1;
    for (name, one) in [&rows[1], &rows[2], &rows[3]] {
        println!(
            "targets ({name}): missed {} = 0 {} (the machine alone lost {} in the same time); jitter p99 {} µs ≤ 100 µs {}",
            one.missed,
            verdict(one.missed == 0),
            floor.missed,
            us(one.jitter[1]),
            verdict(one.jitter[1] <= 100e-6)
        );
    }
    let mut summary = format!("BENCH dds_realtime seconds={seconds}");
    for (name, r) in &rows {
        let key = match *name {
            "default" => "default_",
            "one CPU" => "",
            "one CPU, own network" => "own_network_",
            "… a listener stopped 1 s" => "listener_stopped_",
            _ => "floor_",
        };
        summary += &format!(
            " {key}cycles={} {key}missed={} {key}jitter_p50_us={} {key}jitter_p99_us={} {key}jitter_max_us={}",
            r.cycles, r.missed, us(r.jitter[0]), us(r.jitter[1]), us(r.jitter[2])
        );
        if let Some(l) = r.latency {
            summary += &format!(" {key}latency_p50_us={} {key}latency_p99_us={}", us(l[0]), us(l[1]));
        }
    }
    println!("{summary}");
}
