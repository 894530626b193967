//! feedctl against the real feed_controller and feed_plant_sim executables (from FEED_BIN_DIR,
//! else built with cargo into this test's target dir), ROS_DOMAIN_ID 98.

mod common;
use common::*;
use std::path::PathBuf;
use std::time::Duration;

const D: u16 = 98;
const LIMIT: Duration = Duration::from_secs(30);

fn node_exe(name: &str) -> PathBuf {
    if let Some(dir) = std::env::var_os("FEED_BIN_DIR") {
        let p = PathBuf::from(dir).join(name);
        assert!(p.exists(), "FEED_BIN_DIR has no {name}: {}", p.display());
        return p;
    }
    static BUILT: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    BUILT.get_or_init(|| cargo_build(&["-p", "feed_controller", "-p", "feed_plant_sim", "--bins"]));
    let exe = std::env::current_exe().unwrap();
    let p = exe.parent().unwrap().parent().unwrap().join(name);
    assert!(p.exists(), "{} missing after cargo build", p.display());
    p
}

fn controllers(json_lines: &str) -> Vec<String> {
    json_lines
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["controller"].as_str().unwrap().to_string())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn feedctl_drives_the_real_nodes() {
    let plant = node_exe("feed_plant_sim");
    let controller = node_exe("feed_controller");
    let _plant = start_node(&plant, D, &["--ros-args", "-p", "mode:=realtime"]);
    let _controller = start_node(&controller, D, &[]);

    // status: both nodes, the default controller, a loop running near 1 kHz.
    let st = eventually(LIMIT, "status shows both nodes", || async {
        let r = feedctl_async(D, &["--timeout", "10", "status"]).await;
        (r.code == 0 && r.stdout.contains("  /feed_controller\n") && r.stdout.contains("  /feed_plant_sim\n")).then_some(r)
    })
    .await;
    assert!(st.stdout.contains("controller: pole_placement"), "{st:?}");
    let rate: f64 = st
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("loop rate: ")?.split(' ').next()?.parse().ok())
        .unwrap_or_else(|| panic!("no loop rate: {st:?}"));
    assert!((500.0..1500.0).contains(&rate), "loop rate {rate} Hz: {st:?}");

    let get = feedctl_async(D, &["param", "get", "/feed_plant_sim", "mode"]).await;
    assert_eq!(get.stdout, "String value is: realtime\n", "{get:?}");
    let d = feedctl_async(D, &["param", "describe", "rate_hz"]).await;
    ok(&d);
    assert!(d.stdout.contains("Parameter name: rate_hz\n  Type: double\n"), "{d:?}");

    // Switch to MRAC: the states follow.
    let set = feedctl_async(D, &["param", "set", "controller", "mrac"]).await;
    ok(&set);
    assert_eq!(set.stdout, "Set parameter successful\n");
    eventually(LIMIT, "controller_state shows mrac", || async {
        let r = feedctl_async(D, &["echo", "state", "--count", "1", "--json"]).await;
        (r.code == 0 && controllers(&r.stdout) == ["mrac"]).then_some(())
    })
    .await;
    let echo = feedctl_async(D, &["echo", "state", "--count", "3"]).await;
    ok(&echo);
    assert_eq!(echo.stdout.matches("---\n").count(), 3, "{echo:?}");
    assert_eq!(echo.stdout.matches("\ncontroller: mrac\n").count(), 3, "{echo:?}");
    let st = feedctl_async(D, &["status"]).await;
    assert!(st.stdout.contains("controller: mrac"), "{st:?}");

    // An invalid value is refused with the reason; nothing changes.
    let bad = feedctl_async(D, &["param", "set", "controller", "fuzzy"]).await;
    assert_eq!(bad.code, 1, "{bad:?}");
    assert!(bad.stderr.starts_with("Setting parameter failed: ") && bad.stderr.contains("mrac"), "{bad:?}");
    let get = feedctl_async(D, &["param", "get", "controller"]).await;
    assert_eq!(get.stdout, "String value is: mrac\n", "{get:?}");
    let bad = feedctl_async(D, &["param", "set", "rate_hz", "-5.0"]).await;
    assert_eq!(bad.code, 1, "{bad:?}");

    // The controller takes a profile and a setpoint (it has subscribers on both topics).
    ok(&feedctl_async(D, &["reference", "sine", "--amplitude", "0.05", "--frequency", "2"]).await);
    ok(&feedctl_async(D, &["setpoint", "0.01"]).await);
    let js = feedctl_async(D, &["echo", "joint_states", "--count", "2"]).await;
    ok(&js);
    assert!(js.stdout.contains("- feed_joint\n"), "{js:?}");
}
