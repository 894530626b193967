//! A node process started for a test: SIGINT then SIGKILL when dropped, output in a log file.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// A running executable. Dropping it stops it (SIGINT, up to 5 s to exit cleanly, then SIGKILL).
pub struct NodeProcess {
    name: String,
    child: Option<Child>,
    log: PathBuf,
    status: Option<ExitStatus>,
}

impl NodeProcess {
    /// Starts `exe args…` with ROS_DOMAIN_ID = `domain`; stdout and stderr go to `<dir>/<label>.log`.
    pub fn start(exe: &Path, label: &str, domain: u16, args: &[String], dir: &Path) -> NodeProcess {
        Self::start_with_env(exe, label, domain, args, dir, &[])
    }

    /// [`NodeProcess::start`] with extra environment variables.
    pub fn start_with_env(exe: &Path, label: &str, domain: u16, args: &[String], dir: &Path, env: &[(&str, &str)]) -> NodeProcess {
        Self::spawn(Command::new(exe), exe, label, domain, args, dir, env)
    }

    /// [`NodeProcess::start_with_env`] inside `network` (the node sees its loopback only).
    pub fn start_in(
        network: &crate::network::PrivateNetwork,
        exe: &Path,
        label: &str,
        domain: u16,
        args: &[String],
        dir: &Path,
        env: &[(&str, &str)],
    ) -> NodeProcess {
        Self::spawn(network.command(exe), exe, label, domain, args, dir, env)
    }

    fn spawn(mut cmd: Command, exe: &Path, label: &str, domain: u16, args: &[String], dir: &Path, env: &[(&str, &str)]) -> NodeProcess {
        let log = dir.join(format!("{label}.log"));
        let out = File::create(&log).unwrap_or_else(|e| panic!("cannot create {}: {e}", log.display()));
        let err = out.try_clone().expect("dup log file");
        cmd.args(args).env("ROS_DOMAIN_ID", domain.to_string()).stdin(Stdio::null()).stdout(out).stderr(err);
        for (k, v) in env {
            cmd.env(k, v);
        }
        let child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {}: {e}", exe.display()));
        NodeProcess { name: label.to_string(), child: Some(child), log, status: None }
    }

    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }
    pub fn log_path(&self) -> &Path {
        &self.log
    }

    /// The last `max_lines` lines of the process's output.
    pub fn log_tail(&self, max_lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let from = lines.len().saturating_sub(max_lines);
        format!("--- {} ({}) ---\n{}", self.name, self.log.display(), lines[from..].join("\n"))
    }

    /// Exit status if the process has exited (without waiting).
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Some(c) = self.child.as_mut() {
                if let Ok(Some(s)) = c.try_wait() {
                    self.status = Some(s);
                }
            }
        }
        self.status
    }

    /// Waits for the process to exit by itself, polling every 5 ms, for at most `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<ExitStatus, String> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.try_status() {
                return Ok(s);
            }
            if Instant::now() >= deadline {
                return Err(format!("{} did not exit within {timeout:?}\n{}", self.name, self.log_tail(30)));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends SIGINT and waits up to `timeout` for a clean exit.
    pub fn interrupt(&mut self, timeout: Duration) -> Result<ExitStatus, String> {
        if let Some(s) = self.try_status() {
            return Ok(s);
        }
        if let Some(pid) = self.pid() {
            // SAFETY: plain kill(2) on our own child's pid.
            unsafe {
                libc::kill(pid as libc::pid_t, libc::SIGINT);
            }
        }
        self.wait_exit(timeout)
    }

    /// Asserts the process is still running (it did not crash or refuse its arguments).
    pub fn assert_running(&mut self) {
        if let Some(s) = self.try_status() {
            panic!("{} exited early with {s}\n{}", self.name, self.log_tail(40));
        }
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if self.try_status().is_none() && self.interrupt(Duration::from_secs(5)).is_err() {
            if let Some(c) = self.child.as_mut() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}
