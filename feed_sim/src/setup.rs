//! What a run is made of: both nodes' parameter sets (from the same params files the nodes read,
//! then `--set` overrides), the reference profile (the YAML a user gives `ros2 topic pub`), the
//! duration and any scheduled parameter changes; or a drill cycle (the goal YAML `ros2 action
//! send_goal` takes), which then replaces the reference and ends the run when it ends.

use std::path::PathBuf;

use feed_controller::drill::DrillGoal;
use feed_controller::params::ControllerConfig;
use feed_controller::reference::ReferenceProfile;
use feed_params::{parse_params_yaml_for, ParamSet, Value};
use feed_plant_sim::command_timing::{AppliedCommand, CommandTiming};
use serde::Deserialize;

/// A params file of `launch_scripts/params/` by name (`precision.yaml`, `drill.yaml`, …).
pub fn params_file(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_scripts/params").join(name)
}

/// The paper's design, the base of every run (`launch_scripts/params/paper.yaml`).
pub const PAPER_PARAMS_YAML: &str = include_str!("../../launch_scripts/params/paper.yaml");

/// The two nodes a run closes the loop over, by their params-file section names.
pub const CONTROLLER_NODE: &str = "feed_controller";
pub const PLANT_NODE: &str = "feed_plant_sim";

#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("{0}")]
    ParamsFile(String),
    #[error("--set {arg}: {reason}")]
    Set { arg: String, reason: String },
    #[error("--at {arg}: {reason}")]
    At { arg: String, reason: String },
    #[error("--reference: {0}")]
    Reference(String),
    #[error("--cycle: {0}")]
    Cycle(String),
    #[error("--duration must be a finite number of seconds > 0, got {0}")]
    Duration(f64),
    #[error("invalid {node} configuration: {reason}")]
    Config { node: &'static str, reason: String },
    #[error("--delay-trace {path}: {reason}")]
    DelayTrace { path: String, reason: String },
}

/// A parameter change `at_s` seconds into the run (`--at 10:feed_controller.controller=mrac`),
/// applied between two cycles as the parameter service would.
#[derive(Clone, Debug, PartialEq)]
pub struct ScheduledChange {
    pub at_s: f64,
    pub node: &'static str,
    pub name: String,
    pub value: Value,
}

/// The inputs of one run, validated.
#[derive(Clone, Debug)]
pub struct SimSetup {
    pub controller_params: ParamSet,
    pub plant_params: ParamSet,
    pub reference: ReferenceProfile,
    /// Simulated time; with a cycle, the most it may take.
    pub duration_s: f64,
    pub changes: Vec<ScheduledChange>,
    /// A drill cycle, its goal arriving after the sample of `cycle_after_s` (the reference holds
    /// the measured position until then).
    pub cycle: Option<DrillGoal>,
    pub cycle_after_s: f64,
    /// `--delay-trace`: each period's applied command and delay as a real-time DDS run recorded
    /// them, replayed instead of `command_delay_s` from the sample its first command answered;
    /// beyond its end the plant applies each command as configured.
    pub command_timing: Option<Vec<AppliedCommand>>,
    /// With a trace: the periods its plant stood at 0 V before that sample, which this run's
    /// plant steps through before the loop closes.
    pub rest_periods: usize,
    /// With a trace: the cycles (counted from that sample, ascending) whose sample no command
    /// answered, where this run's controller does not run either.
    pub unanswered_cycles: Vec<usize>,
}

/// With `--cycle` and no `--duration`: the most simulated time a cycle may take [s].
pub const CYCLE_DURATION_LIMIT_S: f64 = 600.0;

/// The command line's inputs, before validation.
#[derive(Clone, Debug, Default)]
pub struct SimArgs {
    pub params_files: Vec<PathBuf>,
    pub sets: Vec<String>,
    pub at: Vec<String>,
    pub reference_yaml: Option<String>,
    pub duration_s: Option<f64>,
    /// `--cycle`: the DrillCycle goal as `ros2 action send_goal` takes it.
    pub cycle_yaml: Option<String>,
    /// `--cycle-after`: the goal arrives after the sample of this time [s] (default 0: the first).
    pub cycle_after_s: Option<f64>,
    /// `--delay-trace`: a feed_plant_sim `delay_trace_file` to replay.
    pub delay_trace: Option<PathBuf>,
    /// `--delay-trace-from`: the replay's loop closes at the sample with this stamp [ns].
    pub delay_trace_from_ns: Option<i64>,
}

/// The fields of a `feed_msgs/action/DrillCycle` goal as `ros2 action send_goal` takes them;
/// absent fields are 0 (the goal's defaults), unknown fields are refused.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct DrillGoalYaml {
    surface_position: f64,
    depth: f64,
    feed_rate: f64,
    approach_clearance: f64,
    rapid_velocity: f64,
    dwell_time: f64,
    retract_position: f64,
    peck_depth: f64,
}

/// Parses a drill goal, e.g. `{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2}`
/// (validated when the cycle starts, against the configuration and the axis' position).
pub fn parse_cycle_yaml(text: &str) -> Result<DrillGoal, SetupError> {
    let y: DrillGoalYaml = serde_yaml_ng::from_str(text).map_err(|e| SetupError::Cycle(e.to_string()))?;
    Ok(DrillGoal {
        surface_position_m: y.surface_position,
        depth_m: y.depth,
        feed_rate_m_s: y.feed_rate,
        approach_clearance_m: y.approach_clearance,
        rapid_velocity_m_s: y.rapid_velocity,
        dwell_time_s: y.dwell_time,
        retract_position_m: y.retract_position,
        peck_depth_m: y.peck_depth,
    })
}

/// The fields of a `feed_msgs/msg/ReferenceProfile` as `ros2 topic pub` takes them; absent fields
/// take the message defaults (0, or "hold"), unknown fields are refused.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct ReferenceYaml {
    header: Option<serde_yaml_ng::Value>,
    waveform: Option<String>,
    amplitude: f64,
    frequency: f64,
    offset: f64,
    phase: f64,
    duration: f64,
}

/// Parses the reference as `ros2 topic pub` would, e.g. `{waveform: sine, amplitude: 0.05, frequency: 2.0}`.
pub fn parse_reference_yaml(text: &str) -> Result<ReferenceProfile, SetupError> {
    let y: ReferenceYaml = serde_yaml_ng::from_str(text).map_err(|e| SetupError::Reference(e.to_string()))?;
    let _ = y.header;
    ReferenceProfile::from_fields(
        y.waveform.as_deref().unwrap_or("hold"),
        y.amplitude,
        y.frequency,
        y.offset,
        y.phase,
        y.duration,
    )
    .map_err(|e| SetupError::Reference(e.to_string()))
}

fn node_of(name: &str) -> Option<&'static str> {
    [CONTROLLER_NODE, PLANT_NODE].into_iter().find(|n| name == *n)
}

/// Splits `NODE.NAME=VALUE` into the node, the parameter name and its value (parsed as YAML, as
/// `-p name:=value` is).
fn parse_assignment(arg: &str) -> Result<(&'static str, String, Value), String> {
    let (key, text) = arg.split_once('=').ok_or("expected NODE.NAME=VALUE")?;
    let (node, name) = key.split_once('.').ok_or("expected NODE.NAME=VALUE")?;
    let node = node_of(node).ok_or_else(|| format!("unknown node '{node}': use {CONTROLLER_NODE} or {PLANT_NODE}"))?;
    let value = feed_params::parse_param_text(text)?.into_value()?;
    Ok((node, name.to_string(), value))
}

impl SimSetup {
    /// Builds the run: paper.yaml, then each params file, then each `--set`, then validates both
    /// configurations whole (as the nodes would at start-up) and every scheduled change in order.
    pub fn from_args(args: &SimArgs) -> Result<SimSetup, SetupError> {
        let mut controller_params = ParamSet::defaults(&feed_controller::params::PARAMS);
        let mut plant_params = ParamSet::defaults(&feed_plant_sim::PARAMS);
        let mut apply_file = |text: &str, origin: &str| -> Result<(), SetupError> {
            for (set, node) in [(&mut controller_params, CONTROLLER_NODE), (&mut plant_params, PLANT_NODE)] {
                let table = set.table();
                let values = parse_params_yaml_for(text, node, "/", |name| table.spec(name).is_some())
                    .map_err(|e| SetupError::ParamsFile(format!("{origin}: {e}")))?;
                for (name, value) in &values {
                    set.set(name, value).map_err(|e| SetupError::ParamsFile(format!("{origin}: {node}: {e}")))?;
                }
            }
            Ok(())
        };
        apply_file(PAPER_PARAMS_YAML, "paper.yaml")?;
        for path in &args.params_files {
            let text = std::fs::read_to_string(path)
                .map_err(|e| SetupError::ParamsFile(format!("cannot read {}: {e}", path.display())))?;
            apply_file(&text, &path.display().to_string())?;
        }
        for arg in &args.sets {
            let (node, name, value) = parse_assignment(arg).map_err(|reason| SetupError::Set { arg: arg.clone(), reason })?;
            let set = if node == CONTROLLER_NODE { &mut controller_params } else { &mut plant_params };
            set.set(&name, &value).map_err(|e| SetupError::Set { arg: arg.clone(), reason: e.to_string() })?;
        }
        check_configs(&controller_params, &plant_params)?;

        let mut changes = Vec::new();
        for arg in &args.at {
            let err = |reason: String| SetupError::At { arg: arg.clone(), reason };
            let (time, assignment) = arg.split_once(':').ok_or_else(|| err("expected SECONDS:NODE.NAME=VALUE".into()))?;
            let at_s: f64 = time.parse().map_err(|_| err(format!("'{time}' is not a time in seconds")))?;
            if !(at_s.is_finite() && at_s >= 0.0) {
                return Err(err(format!("time {at_s} must be ≥ 0")));
            }
            let (node, name, value) = parse_assignment(assignment).map_err(err)?;
            changes.push(ScheduledChange { at_s, node, name, value });
        }
        changes.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        // Check the schedule now, as the parameter service would check each change then.
        let (mut c, mut p) = (controller_params.clone(), plant_params.clone());
        for change in &changes {
            let set = if change.node == CONTROLLER_NODE { &mut c } else { &mut p };
            set.set_at_runtime(&change.name, &change.value)
                .map_err(|e| SetupError::At { arg: format!("{}:{}.{}", change.at_s, change.node, change.name), reason: e.to_string() })?;
            check_configs(&c, &p)?;
        }

        // --reference, else the node's own reference.* parameters, else the paper's sine.
        let controller = ControllerConfig::from_params(&controller_params)
            .map_err(|e| SetupError::Config { node: CONTROLLER_NODE, reason: e.to_string() })?;
        let reference = match &args.reference_yaml {
            Some(text) => parse_reference_yaml(text)?,
            None => feed_controller::params::initial_profile(&controller_params, &controller.stroke, &controller.limits)
                .map_err(|e| SetupError::Reference(e.to_string()))?
                .unwrap_or(ReferenceProfile::PAPER_SINE),
        };
        let cycle = args.cycle_yaml.as_deref().map(parse_cycle_yaml).transpose()?;
        let default_duration_s = if cycle.is_some() { CYCLE_DURATION_LIMIT_S } else { 20.0 };
        let duration_s = args.duration_s.unwrap_or(default_duration_s);
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(SetupError::Duration(duration_s));
        }
        reference.validate(&controller.stroke, &controller.limits).map_err(|e| SetupError::Reference(e.to_string()))?;
        let cycle_after_s = args.cycle_after_s.unwrap_or(0.0);
        if !(cycle_after_s.is_finite() && cycle_after_s >= 0.0) {
            return Err(SetupError::Cycle(format!("--cycle-after {cycle_after_s}: a time >= 0 s")));
        }
        let replay = args.delay_trace.as_deref().map(|path| read_command_timing(path, &plant_params)).transpose()?;
        if args.delay_trace_from_ns.is_some() && args.delay_trace.is_none() {
            return Err(SetupError::DelayTrace { path: String::new(), reason: "--delay-trace-from needs --delay-trace".into() });
        }
        let start = match (&replay, args.delay_trace.as_deref(), args.delay_trace_from_ns) {
            (Some(trace), Some(path), Some(stamp_ns)) => Some(trace.from_stamp(stamp_ns).ok_or_else(|| SetupError::DelayTrace {
                path: path.display().to_string(),
                reason: format!(
                    "--delay-trace-from {stamp_ns}: not the stamp of one of its periods (the first is {:?} ns, {} periods of {} s)",
                    trace.first_stamp_ns,
                    trace.periods.len(),
                    trace.period_s
                ),
            })?),
            (Some(trace), _, _) => Some(trace.from_first_answer()),
            (None, _, _) => None,
        };
        let (rest_periods, command_timing) = match start {
            Some((rest, periods)) => (rest, Some(periods.to_vec())),
            None => (0, None),
        };
        let unanswered_cycles = replay.as_ref().map_or(Vec::new(), |t| t.unanswered.iter().filter_map(|k| k.checked_sub(rest_periods)).collect());
        Ok(SimSetup {
            controller_params,
            plant_params,
            reference,
            duration_s: duration_s + cycle_after_s,
            changes,
            cycle,
            cycle_after_s,
            command_timing,
            rest_periods,
            unanswered_cycles,
        })
    }
}

/// A `delay_trace_file`, checked: recorded at this run's rate, every delay within a period.
fn read_command_timing(path: &std::path::Path, plant: &ParamSet) -> Result<CommandTiming, SetupError> {
    let err = |reason: String| SetupError::DelayTrace { path: path.display().to_string(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let trace: CommandTiming = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    let period_s = 1.0 / plant.f64("rate_hz");
    if !((trace.period_s - period_s).abs() <= 1e-9 * period_s.max(1.0)) {
        return Err(err(format!("recorded with a period of {} s, this run's is {period_s} s (rate_hz)", trace.period_s)));
    }
    if let Some((k, p)) = trace.periods.iter().enumerate().find(|(_, p)| !(p.delay_s >= 0.0 && p.delay_s < period_s)) {
        return Err(err(format!("period {k}: delay {} s is not within [0, {period_s}) s", p.delay_s)));
    }
    Ok(trace)
}

fn check_configs(controller: &ParamSet, plant: &ParamSet) -> Result<(), SetupError> {
    feed_controller::params::ControllerConfig::from_params(controller)
        .map_err(|e| SetupError::Config { node: CONTROLLER_NODE, reason: e.to_string() })?;
    feed_plant_sim::PlantConfig::from_params(plant)
        .map_err(|e| SetupError::Config { node: PLANT_NODE, reason: e.to_string() })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_yaml_as_ros2_topic_pub_takes_it() {
        let r = parse_reference_yaml("{waveform: sine, amplitude: 0.05, frequency: 2.0}").unwrap();
        assert_eq!(r, ReferenceProfile::PAPER_SINE);
        assert!(parse_reference_yaml("{waveform: square}").unwrap_err().to_string().contains("square"));
        assert!(parse_reference_yaml("{amplitud: 1}").unwrap_err().to_string().contains("unknown field"));
    }

    #[test]
    fn cycle_yaml_as_ros2_action_send_goal_takes_it() {
        let g = parse_cycle_yaml("{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}").unwrap();
        assert_eq!((g.surface_position_m, g.depth_m, g.feed_rate_m_s, g.dwell_time_s, g.peck_depth_m), (0.02, 0.01, 0.002, 0.2, 0.0));
        assert!(parse_cycle_yaml("{depht: 0.01}").unwrap_err().to_string().contains("unknown field"));
        let s = SimSetup::from_args(&SimArgs { cycle_yaml: Some("{depth: 0.01, feed_rate: 0.002}".into()), ..SimArgs::default() }).unwrap();
        assert_eq!(s.duration_s, CYCLE_DURATION_LIMIT_S);
    }

    #[test]
    fn overrides_and_rejections() {
        let args = SimArgs {
            sets: vec!["feed_plant_sim.friction.coulomb=0".into(), "feed_controller.controller=mrac".into()],
            ..SimArgs::default()
        };
        let s = SimSetup::from_args(&args).unwrap();
        assert_eq!(s.plant_params.f64("friction.coulomb"), 0.0);
        assert_eq!(s.controller_params.str("controller"), "mrac");
        for bad in ["feed_plant_sim.friction.coulomb=nan", "feed_controller.controller=pid", "nobody.x=1", "feed_plant_sim.nope=1"] {
            let args = SimArgs { sets: vec![bad.into()], ..SimArgs::default() };
            assert!(SimSetup::from_args(&args).is_err(), "{bad} must be refused");
        }
        let args = SimArgs { reference_yaml: Some("{waveform: sine, amplitude: 0.5, frequency: 1}".into()), ..SimArgs::default() };
        assert!(SimSetup::from_args(&args).unwrap_err().to_string().contains("stroke"), "out-of-stroke sine");
    }

    #[test]
    fn reference_parameters_give_the_profile_when_no_reference_is_given() {
        let sets = |w: &str| vec![format!("feed_controller.reference.waveform={w}"), "feed_controller.reference.offset=0.01".into()];
        let s = SimSetup::from_args(&SimArgs { sets: sets("step"), ..SimArgs::default() }).unwrap();
        assert_eq!((s.reference.waveform.name(), s.reference.offset_m), ("step", 0.01));
        let with_yaml = SimArgs { sets: sets("step"), reference_yaml: Some("{waveform: hold}".into()), ..SimArgs::default() };
        assert_eq!(SimSetup::from_args(&with_yaml).unwrap().reference.waveform.name(), "hold", "--reference wins");
        assert_eq!(SimSetup::from_args(&SimArgs::default()).unwrap().reference, ReferenceProfile::PAPER_SINE);
        let out = SimArgs { sets: vec!["feed_controller.reference.waveform=step".into(), "feed_controller.reference.amplitude=0.5".into()], ..SimArgs::default() };
        assert!(SimSetup::from_args(&out).unwrap_err().to_string().contains("stroke"));
    }

    #[test]
    fn scheduled_changes_are_checked_up_front() {
        let args = SimArgs { at: vec!["10:feed_controller.controller=mrac".into()], ..SimArgs::default() };
        assert_eq!(SimSetup::from_args(&args).unwrap().changes[0].at_s, 10.0);
        let args = SimArgs { at: vec!["1:feed_controller.controller=nope".into()], ..SimArgs::default() };
        assert!(SimSetup::from_args(&args).is_err());
    }
}
