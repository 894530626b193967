//! A `Series` from any bag of the project (feature `bag`).
//!
//! - Samples: every message on the topic ending in `feed/controller_state` (any namespace), in
//!   the bag's log-time order; time = header stamp − the first state's stamp.
//! - Latency: a DriveCommand's header stamp is the stamp of the joint_states sample it answers;
//!   latency = log time of the command − log time of that joint_states message (same namespace).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use feed_bag::{BagMessage, BagReader};
use feed_msgs::from_cdr;
use feed_msgs::msg::ControllerState;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_msgs::topics::{COMMAND, CONTROLLER_STATE, JOINT_STATES};

use crate::error::ReportError;
use crate::series::{Sample, Series, MAX_THETA};

/// What was read from a bag, besides the series.
#[derive(Clone, Debug)]
pub struct BagRun {
    pub series: Series,
    /// The controller_state topic used, e.g. `/feed/controller_state`.
    pub state_topic: String,
    /// Controller of the last state message.
    pub controller: String,
    /// MRAC structure of the last state message.
    pub mrac_structure: String,
    /// Commands whose stamp matched a recorded joint_states message.
    pub matched_commands: usize,
    /// Commands with no recorded joint_states of the same stamp (or logged before it).
    pub unmatched_commands: usize,
    /// Length of the longest θ (θ beyond `MAX_THETA` are not kept).
    pub theta_len: usize,
}

/// Reads the bag at `path`. `namespace` picks among several controller_state topics
/// (e.g. `/robot1`); None requires exactly one. `command_limit_v` is the drive's saturation [V].
pub fn series_from_bag(path: &Path, namespace: Option<&str>, command_limit_v: f64) -> Result<BagRun, ReportError> {
    let bag_error = |e: &dyn std::fmt::Display| ReportError::Bag { path: path.to_owned(), reason: e.to_string() };
    let reader = BagReader::open(path).map_err(|e| bag_error(&e))?;
    let topic_names: Vec<&str> = reader.topics().iter().map(|t| t.name.as_str()).collect();
    let state_topic = choose_state_topic(path, &topic_names, namespace)?;
    let ns = CONTROLLER_STATE.namespace_in(&state_topic).expect("chosen among the controller_state topics");
    let joint_topic = JOINT_STATES.in_namespace(ns);
    let command_topic = COMMAND.in_namespace(ns);

    let mut states: Vec<ControllerState> = Vec::new();
    let mut joint_log_ns: HashMap<i64, u64> = HashMap::new();
    let mut commands: Vec<(i64, u64)> = Vec::new();
    for message in reader.messages().map_err(|e| bag_error(&e))? {
        let message = message.map_err(|e| bag_error(&e))?;
        let topic: &str = &message.topic;
        if topic == state_topic {
            states.push(decode(path, &message)?);
        } else if topic == joint_topic {
            let joint: JointState = decode(path, &message)?;
            joint_log_ns.entry(joint.header.stamp.to_nanos()).or_insert(message.log_time_ns);
        } else if topic == command_topic {
            // Only the stamp counts here: read the header the command starts with, so that bags
            // recorded before `planned_voltage` was added read as well.
            let header: Header = decode(path, &message)?;
            commands.push((header.stamp.to_nanos(), message.log_time_ns));
        }
    }
    // One writer's samples arrive in order, but a recorder that joins late can receive a reliable
    // writer's queued history after the first live samples: the run is its cycles in stamp order,
    // each once (a lockstep re-send repeats a stamp).
    states.sort_by_key(|s| s.header.stamp.to_nanos());
    states.dedup_by_key(|s| s.header.stamp.to_nanos());
    build_run(path, state_topic, &states, &joint_log_ns, &commands, command_limit_v)
}

fn choose_state_topic(path: &Path, topics: &[&str], namespace: Option<&str>) -> Result<String, ReportError> {
    let candidates: Vec<&str> = topics
        .iter()
        .copied()
        .filter(|t| CONTROLLER_STATE.namespace_in(t).is_some())
        .filter(|t| namespace.is_none_or(|ns| *t == CONTROLLER_STATE.in_namespace(ns)))
        .collect();
    match candidates.as_slice() {
        [one] => Ok((*one).to_owned()),
        [] => Err(ReportError::NoControllerState { path: path.to_owned(), topics: topics.join(", ") }),
        many => Err(ReportError::Bag {
            path: path.to_owned(),
            reason: format!("several controller_state topics ({}); choose one with --namespace", many.join(", ")),
        }),
    }
}

fn decode<T: serde::de::DeserializeOwned>(path: &Path, message: &BagMessage) -> Result<T, ReportError> {
    from_cdr(&message.data).map_err(|e| ReportError::Decode {
        path: PathBuf::from(path),
        topic: message.topic.to_string(),
        log_time_ns: message.log_time_ns,
        reason: e.to_string(),
    })
}

fn build_run(
    path: &Path,
    state_topic: String,
    states: &[ControllerState],
    joint_log_ns: &HashMap<i64, u64>,
    commands: &[(i64, u64)],
    command_limit_v: f64,
) -> Result<BagRun, ReportError> {
    let first = states.first().ok_or_else(|| ReportError::NoControllerState {
        path: path.to_owned(),
        topics: format!("{state_topic} (no messages)"),
    })?;
    let theta_len = states.iter().map(|s| s.theta.len()).max().unwrap_or(0);
    let mut series = Series::with_capacity(states.len(), theta_len.min(MAX_THETA), command_limit_v)?;
    let start_ns = first.header.stamp.to_nanos();
    for state in states {
        let time_s = (state.header.stamp.to_nanos() - start_ns) as f64 * 1e-9;
        series.note_controller(time_s, &state.controller)?;
        series.note_drill_phase(time_s, &state.drill_phase)?;
        series.push(sample_of(time_s, state))?;
    }
    let (mut matched_commands, mut unmatched_commands) = (0, 0);
    for &(stamp_ns, command_log_ns) in commands {
        match joint_log_ns.get(&stamp_ns) {
            Some(&joint_ns) if command_log_ns >= joint_ns => {
                series.push_latency((command_log_ns - joint_ns) as f64 * 1e-9)?;
                matched_commands += 1;
            }
            _ => unmatched_commands += 1,
        }
    }
    let last = &states[states.len() - 1];
    Ok(BagRun {
        series,
        state_topic,
        controller: last.controller.clone(),
        mrac_structure: last.mrac_structure.clone(),
        matched_commands,
        unmatched_commands,
        theta_len,
    })
}

fn sample_of(time_s: f64, state: &ControllerState) -> Sample {
    let mut theta = [f64::NAN; MAX_THETA];
    for (slot, &value) in theta.iter_mut().zip(state.theta.iter()) {
        *slot = value;
    }
    Sample {
        time_s,
        reference_m: state.reference,
        position_m: state.position,
        tracking_error_m: state.tracking_error,
        model_error_m: state.model_error,
        reference_model_m: state.reference_model_output,
        command_v: state.command,
        theta,
    }
}
