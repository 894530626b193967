//! `cpu_affinity` pins every thread of the node, the DDS threads started after the parameters were
//! read included; the start-up log says so.
#![cfg(feature = "node")]

mod node_common;

use node_common::{scratch, PlantProcess};
use std::time::Duration;

const DOMAIN: u16 = 65;

fn cpus_allowed(pid: i32) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let task = entry.unwrap().path();
        let status = std::fs::read_to_string(task.join("status")).unwrap_or_default();
        let comm = std::fs::read_to_string(task.join("comm")).unwrap_or_default().trim().to_string();
        if let Some(line) = status.lines().find(|l| l.starts_with("Cpus_allowed_list:")) {
            out.push((comm, line.split_whitespace().nth(1).unwrap_or("").to_string()));
        }
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_thread_of_the_node_runs_on_the_cpu_asked_for() {
    let dir = scratch("cpu_affinity");
    // Lockstep without a controller: the node starts and waits for peers, every thread created.
    let mut plant = PlantProcess::start_with_env(
        DOMAIN,
        &dir,
        &["mode:=lockstep", "cpu_affinity:=0"],
        &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")],
    );
    plant.wait_log("waiting for a subscriber", Duration::from_secs(20)).await;
    let threads = cpus_allowed(plant.pid());
    assert!(threads.iter().any(|(comm, _)| comm.starts_with("RustDDS")), "no DDS thread among {threads:?}");
    assert!(threads.len() >= 4, "{threads:?}");
    for (comm, cpus) in &threads {
        assert_eq!(cpus, "0", "thread {comm} may run on CPUs {cpus}");
    }
    let log = plant.stderr_text();
    assert!(log.contains("pinned to CPU 0"), "{log}");
    assert!(log.contains("discovery range LOCALHOST"), "{log}");
    plant.signal(libc::SIGINT);
    assert_eq!(plant.wait_exit(Duration::from_secs(10)).await.code(), Some(0), "{}", plant.stderr_text());
}
