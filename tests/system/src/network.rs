//! A private network namespace with loopback only, for the real-time runs: their nodes' DDS
//! traffic then shares the kernel's network stack with nothing of the host's.
//!
//! Measured on this 2-core VM (issue 11, `realtime_with_delay_tracks_like_feed_sim`): the same
//! controller and plant on one CPU under SCHED_FIFO answered with a latency p99 of 0.48–0.58 ms
//! in the host's own namespace and 0.23–0.34 ms in a private one, where they missed a few periods
//! in 22,000 instead of 40–120. A second interface with the host's address (a veth) in the private
//! namespace left it at 0.23 ms. Not the cause either: the namespace's sysctls (the same), packet
//! taps (none), conntrack (no entries), the host's traffic (none on eth0 meanwhile), the loop's
//! own datagrams (the same destinations, 127.0.0.1), the kernel's DAMON thread (it ran on the
//! other CPU in a host run with the long tail), the controller's profile (the same functions in
//! the same shares). ksoftirqd/1 at SCHED_FIFO 60 cut the host's missed periods (90 → 10 in 30 s)
//! but not its tail. The cause is not found; a real-time axis would in any case have its own
//! network, as this gives it.

use std::process::Command;

/// A network namespace made for a test (`ip netns add`), with loopback up and multicast routed
/// over it (DDS discovery), deleted when dropped with any process still in it.
pub struct PrivateNetwork {
    name: String,
}

impl PrivateNetwork {
    /// Makes namespace `name` (one left from an earlier run is replaced). An error says why it
    /// cannot be made here (not root, no iproute2).
    pub fn create(name: &str) -> Result<PrivateNetwork, String> {
        remove(name);
        let network = PrivateNetwork { name: name.to_string() };
        ip(&["netns", "add", name])?;
        for args in [&["link", "set", "lo", "up"][..], &["link", "set", "lo", "multicast", "on"], &["route", "add", "224.0.0.0/4", "dev", "lo"]] {
            ip(&[&["netns", "exec", name, "ip"][..], args].concat())?;
        }
        Ok(network)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// `exe` to run inside the namespace (`ip netns exec` execs it: the child's pid is the exe's).
    pub fn command(&self, exe: &std::path::Path) -> Command {
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &self.name]).arg(exe);
        cmd
    }
}

impl Drop for PrivateNetwork {
    fn drop(&mut self) {
        remove(&self.name);
    }
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("cannot run ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// Kills what still runs in namespace `name` and deletes it (nothing when there is none).
fn remove(name: &str) {
    if let Ok(out) = Command::new("ip").args(["netns", "pids", name]).output() {
        for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
            let _ = Command::new("kill").args(["-9", pid]).status();
        }
    }
    let _ = Command::new("ip").args(["netns", "del", name]).stderr(std::process::Stdio::null()).status();
}
