//! Starting the real nodes the way a user does: the paper's params file, then `-p` overrides.

use crate::process::NodeProcess;
use std::path::Path;

/// `-p name:=value` pairs.
pub type Overrides<'a> = &'a [(&'a str, &'a str)];

/// The paper sine as the controller's initial-profile parameters (`{waveform: sine, amplitude:
/// 0.05, frequency: 2.0}`), so the controller follows it from its first sample, as feed_sim does.
pub const PAPER_SINE_PARAMS: &[(&str, &str)] =
    &[("reference.waveform", "sine"), ("reference.amplitude", "0.05"), ("reference.frequency", "2.0")];

/// The paper sine as feed_sim's `--reference` YAML.
pub const PAPER_SINE_YAML: &str = "{waveform: sine, amplitude: 0.05, frequency: 2.0}";

/// `--ros-args --params-file paper.yaml -p a:=b …`.
pub fn ros_args(overrides: &[(&str, &str)]) -> Vec<String> {
    let mut args = vec!["--ros-args".to_string(), "--params-file".to_string(), crate::paper_params_file().display().to_string()];
    for (k, v) in overrides {
        args.push("-p".into());
        args.push(format!("{k}:={v}"));
    }
    args
}

/// Starts `exe` (found by [`crate::bins::require`]) with [`ros_args`].
pub fn start(exe: &str, domain: u16, dir: &Path, overrides: &[(&str, &str)]) -> NodeProcess {
    start_with_env(exe, domain, dir, overrides, &[])
}

/// [`start`] with extra environment variables.
pub fn start_with_env(exe: &str, domain: u16, dir: &Path, overrides: &[(&str, &str)], env: &[(&str, &str)]) -> NodeProcess {
    NodeProcess::start_with_env(&crate::bins::require(exe), exe, domain, &ros_args(overrides), dir, env)
}

/// The controller with the paper's params and `overrides`.
pub fn controller(domain: u16, dir: &Path, overrides: &[(&str, &str)]) -> NodeProcess {
    start("feed_controller", domain, dir, overrides)
}

/// The plant with the paper's params and `overrides`.
pub fn plant(domain: u16, dir: &Path, overrides: &[(&str, &str)]) -> NodeProcess {
    start("feed_plant_sim", domain, dir, overrides)
}

/// feed_sim's library run of the same setup: the paper's params, then `NODE.NAME=VALUE` sets.
pub fn feed_sim_setup(sets: &[&str], reference_yaml: &str, duration_s: f64) -> feed_sim::SimSetup {
    let args = feed_sim::SimArgs {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        reference_yaml: Some(reference_yaml.to_string()),
        duration_s: Some(duration_s),
        ..feed_sim::SimArgs::default()
    };
    feed_sim::SimSetup::from_args(&args).unwrap_or_else(|e| panic!("feed_sim setup: {e}"))
}
