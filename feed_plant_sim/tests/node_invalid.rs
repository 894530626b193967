//! Bad start-up parameters: the node refuses to start, says why, and exits with code 2 before it
//! joins DDS.
#![cfg(feature = "node")]

mod node_common;

use node_common::{scratch, PlantProcess};
use std::time::Duration;

const DOMAIN: u16 = 64;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_parameters_at_start_exit_with_code_2_and_a_reason() {
    for (i, (params, needles)) in [
        (vec!["friction.coulomb:=-1"], vec!["friction.coulomb", "out of range", "[0.0, 10.0]"]),
        (vec!["mode:=warp"], vec!["mode", "realtime, lockstep"]),
        (vec!["rate_hz:=0.0"], vec!["rate_hz", "(0.0, 100000.0]"]),
        (vec!["stroke.min_m:=0.5", "stroke.max_m:=0.2"], vec!["stroke.min_m", "must be below stroke.max_m"]),
        (vec!["duration_s:=-3.0"], vec!["duration_s", "out of range"]),
        (vec!["no_such_parameter:=1"], vec!["no_such_parameter"]),
        (vec!["cpu_affinity:=-2"], vec!["cpu_affinity", "out of range", "[-1, 1023]"]),
        // In the table's range, but no CPU of this machine.
        (vec!["cpu_affinity:=1000"], vec!["cpu_affinity 1000", "not a CPU this process may run on"]),
        (vec!["thread_priority:=100"], vec!["thread_priority", "out of range", "[0, 99]"]),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = scratch(&format!("invalid_{i}"));
        let mut plant = PlantProcess::start(DOMAIN, &dir, &params);
        let status = plant.wait_exit(Duration::from_secs(20)).await;
        let err = plant.stderr_text();
        assert_eq!(status.code(), Some(2), "{params:?}: stderr:\n{err}");
        for needle in needles {
            assert!(err.contains(needle), "{params:?}: '{needle}' missing from:\n{err}");
        }
        assert!(!err.contains("started on ROS_DOMAIN_ID"), "{params:?} must fail before the node starts");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_discovery_range_the_node_cannot_honour_exits_with_code_2_and_a_reason() {
    for (i, (value, needle)) in [("OFF", "not supported"), ("LAN", "'LAN' is not valid")].into_iter().enumerate() {
        let dir = scratch(&format!("discovery_{i}"));
        let mut plant = PlantProcess::start_with_env(DOMAIN, &dir, &[], &[("ROS_AUTOMATIC_DISCOVERY_RANGE", value)]);
        let status = plant.wait_exit(Duration::from_secs(20)).await;
        let err = plant.stderr_text();
        assert_eq!(status.code(), Some(2), "{value}: stderr:\n{err}");
        assert!(err.contains(needle), "{value}: '{needle}' missing from:\n{err}");
    }
}
