//! `cpu_affinity` pins every thread of the node, the DDS threads started after the parameters were
//! read included, and `thread_priority` puts each under SCHED_FIFO (where the process may: without
//! the privilege the node warns and runs on); the start-up log says so.
#![cfg(feature = "node")]

mod node_common;

use node_common::{scratch, PlantProcess};
use std::time::Duration;

const DOMAIN: u16 = 65;

/// Per thread: name, allowed CPUs, (rt_priority, policy) from /proc.
fn threads(pid: i32) -> Vec<(String, String, (u32, u32))> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let task = entry.unwrap().path();
        let status = std::fs::read_to_string(task.join("status")).unwrap_or_default();
        let comm = std::fs::read_to_string(task.join("comm")).unwrap_or_default().trim().to_string();
        // stat fields after the ")" closing the name: state is field 3, rt_priority 40, policy 41.
        let stat = std::fs::read_to_string(task.join("stat")).unwrap_or_default();
        let fields: Vec<&str> = stat.rsplit_once(')').map_or("", |(_, rest)| rest).split_whitespace().collect();
        let field = |n: usize| fields.get(n - 3).and_then(|f| f.parse().ok()).unwrap_or(u32::MAX);
        if let Some(line) = status.lines().find(|l| l.starts_with("Cpus_allowed_list:")) {
            out.push((comm, line.split_whitespace().nth(1).unwrap_or("").to_string(), (field(40), field(41))));
        }
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_thread_of_the_node_runs_on_the_cpu_and_at_the_priority_asked_for() {
    let dir = scratch("cpu_affinity");
    // Lockstep without a controller: the node starts and waits for peers, every thread created.
    let mut plant = PlantProcess::start_with_env(
        DOMAIN,
        &dir,
        &["mode:=lockstep", "cpu_affinity:=0", "thread_priority:=10"],
        &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")],
    );
    plant.wait_log("waiting for a subscriber", Duration::from_secs(20)).await;
    let threads = threads(plant.pid());
    assert!(threads.iter().any(|(comm, ..)| comm.starts_with("RustDDS")), "no DDS thread among {threads:?}");
    assert!(threads.len() >= 4, "{threads:?}");
    let log = plant.stderr_text();
    let fifo = !log.contains("SCHED_FIFO refused");
    for (comm, cpus, sched) in &threads {
        assert_eq!(cpus, "0", "thread {comm} may run on CPUs {cpus}");
        if fifo {
            assert_eq!(*sched, (10, libc::SCHED_FIFO as u32), "thread {comm}: (rt_priority, policy)");
        }
    }
    assert!(log.contains("pinned to CPU 0"), "{log}");
    assert!(log.contains(if fifo { "SCHED_FIFO 10" } else { "normal scheduling" }), "{log}");
    assert!(log.contains("discovery range LOCALHOST"), "{log}");
    plant.signal(libc::SIGINT);
    assert_eq!(plant.wait_exit(Duration::from_secs(10)).await.code(), Some(0), "{}", plant.stderr_text());
}
