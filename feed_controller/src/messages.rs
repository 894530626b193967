//! Conversions between the library's values and the `feed_msgs` message structs, shared by the
//! `feed_controller` node and by `feed_sim`'s bag writer (so an offline bag and a DDS run carry
//! the same fields). No DDS here: `feed_msgs` is plain serde structs.

use feed_msgs::action::{DrillCycleFeedback, DrillCycleGoal, DrillCycleResult};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile as ReferenceProfileMsg};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;

use crate::drill::{DrillFeedback, DrillGoal, DrillResult};
use crate::reference::{ReferenceError, ReferenceProfile};
use crate::supervisor::{ControllerOutput, Fault};

/// The joint the controller reads on `feed/joint_states`.
pub use feed_msgs::topics::FEED_JOINT as JOINT_NAME;

/// The `feed/command` of one cycle, stamped with the stamp of the measurement it answers: the
/// command and, when there is one, its plan for the next period.
pub fn drive_command(stamp: Time, out: &ControllerOutput) -> DriveCommand {
    DriveCommand {
        header: Header { stamp, frame_id: String::new() },
        voltage: out.command_v,
        planned_voltage: if out.planned_command_v.is_finite() { vec![out.planned_command_v] } else { Vec::new() },
    }
}

/// Per-cycle figures the node adds to a [`ControllerOutput`] on `feed/controller_state`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleInfo {
    /// Control cycle counter since start (0 for the first).
    pub cycle: u64,
    /// Profiles and setpoints refused since start.
    pub rejected_references: u64,
    /// Time spent in `Supervisor::update` [s].
    pub compute_time_s: f64,
    /// Sample receipt → command published [s].
    pub loop_latency_s: f64,
    /// `feed/joint_states` samples refused since start (implausible, stamps, malformed).
    pub refused_joint_states: u64,
    pub refused_setpoints: u64,
    pub refused_reference_profiles: u64,
    /// Interruptions longer than `measurement_timeout_s`, and the last one's length [s].
    pub stalls: u64,
    pub last_stall_duration_s: f64,
}

/// The `feed/controller_state` message of one cycle. `measurement_timed_out` comes from
/// `out.fault`.
pub fn controller_state(stamp: Time, out: &ControllerOutput, info: &CycleInfo) -> ControllerState {
    let mut msg = ControllerState::default();
    fill_controller_state(&mut msg, stamp, out, info);
    msg
}

/// As [`controller_state`], into an existing message (reuses its `theta` and string buffers).
pub fn fill_controller_state(msg: &mut ControllerState, stamp: Time, out: &ControllerOutput, info: &CycleInfo) {
    msg.header.stamp = stamp;
    msg.controller.clear();
    msg.controller.push_str(out.controller.name());
    msg.mrac_structure.clear();
    msg.mrac_structure.push_str(out.structure.name());
    msg.reference = out.reference_m;
    msg.reference_velocity = out.reference_velocity_m_s;
    msg.position = out.position_m;
    msg.velocity_estimate = out.velocity_estimate_m_s;
    msg.acceleration_estimate = out.acceleration_estimate_m_s2;
    msg.tracking_error = out.tracking_error_m;
    msg.reference_model_output = out.reference_model_m;
    msg.model_error = out.model_error_m;
    msg.command = out.command_v;
    msg.command_unsaturated = out.command_unsaturated_v;
    msg.saturated = out.saturated;
    msg.theta.clear();
    msg.theta.extend_from_slice(out.theta());
    msg.rho = out.rho;
    msg.adaptation_enabled = out.adaptation_active;
    msg.measurement_timed_out = out.fault == Fault::MeasurementTimeout;
    msg.rejected_references = info.rejected_references;
    msg.cycle = info.cycle;
    msg.compute_time = info.compute_time_s;
    msg.loop_latency = info.loop_latency_s;
    msg.friction_compensation = out.friction_compensation_v;
    msg.disturbance_estimate = out.disturbance_estimate_v;
    msg.measured_period = out.measured_period_s;
    msg.sample_period_mismatch = out.sample_period_mismatch;
    msg.mrac_guard_trips = out.mrac_guard_trips;
    msg.mrac_fallback_active = out.mrac_fallback_active;
    msg.drill_phase.clear();
    if let Some(phase) = out.drill_phase {
        msg.drill_phase.push_str(phase.name());
    }
    msg.refused_joint_states = info.refused_joint_states;
    msg.refused_setpoints = info.refused_setpoints;
    msg.refused_reference_profiles = info.refused_reference_profiles;
    msg.stalls = info.stalls;
    msg.last_stall_duration = info.last_stall_duration_s;
}

/// The message a controller publishes on feed/controller_state for one cycle, as feed_sim records
/// it (no timing figures).
pub fn controller_state_msg(stamp: Time, out: &ControllerOutput, cycle: u64) -> ControllerState {
    controller_state(stamp, out, &CycleInfo { cycle, ..CycleInfo::default() })
}

/// A `feed/reference_profile` message as a library profile (the waveform by name; the fields
/// are validated against the stroke by `Supervisor::set_profile`, not here).
pub fn reference_profile(msg: &ReferenceProfileMsg) -> Result<ReferenceProfile, ReferenceError> {
    ReferenceProfile::from_fields(&msg.waveform, msg.amplitude, msg.frequency, msg.offset, msg.phase, msg.duration)
}

/// A library profile as the `feed/reference_profile` message (header zero: starts on receipt).
pub fn reference_profile_msg(profile: &ReferenceProfile) -> ReferenceProfileMsg {
    ReferenceProfileMsg {
        header: Header::default(),
        waveform: profile.waveform.name().to_string(),
        amplitude: profile.amplitude_m,
        frequency: profile.frequency_hz,
        offset: profile.offset_m,
        phase: profile.phase_rad,
        duration: profile.duration_s,
    }
}

/// Why a `feed/joint_states` sample was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    #[error("no position (position is empty)")]
    NoPosition,
    #[error("no joint named {JOINT_NAME} in name {0:?}")]
    NoJoint(Vec<String>),
    #[error("{JOINT_NAME} is entry {index} of name but position has {len} entries")]
    MissingPosition { index: usize, len: usize },
    #[error("the position of {JOINT_NAME} is not finite ({0})")]
    NonFinite(f64),
}

/// The feed joint's position in a `feed/joint_states` sample: `position[i]` for `name[i] ==
/// feed_joint`, or `position[0]` when `name` is empty. Refuses empty, mismatched and non-finite
/// samples.
pub fn joint_position(msg: &JointState) -> Result<f64, SampleError> {
    let index = if msg.name.is_empty() {
        0
    } else {
        msg.name.iter().position(|n| n == JOINT_NAME).ok_or_else(|| SampleError::NoJoint(msg.name.clone()))?
    };
    if msg.position.is_empty() {
        return Err(SampleError::NoPosition);
    }
    let y = *msg.position.get(index).ok_or(SampleError::MissingPosition { index, len: msg.position.len() })?;
    if !y.is_finite() {
        return Err(SampleError::NonFinite(y));
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ControllerConfig;
    use crate::supervisor::Supervisor;

    fn joint(name: &[&str], position: &[f64]) -> JointState {
        JointState {
            name: name.iter().map(|s| s.to_string()).collect(),
            position: position.to_vec(),
            ..JointState::default()
        }
    }

    #[test]
    fn joint_position_by_name_or_index_zero() {
        assert_eq!(joint_position(&joint(&[], &[0.01, 0.5])), Ok(0.01));
        assert_eq!(joint_position(&joint(&["other", JOINT_NAME], &[0.5, 0.02])), Ok(0.02));
        assert_eq!(joint_position(&joint(&[], &[])), Err(SampleError::NoPosition));
        assert!(matches!(joint_position(&joint(&["other"], &[0.1])), Err(SampleError::NoJoint(_))));
        assert_eq!(
            joint_position(&joint(&["a", JOINT_NAME], &[0.1])),
            Err(SampleError::MissingPosition { index: 1, len: 1 })
        );
        assert!(matches!(joint_position(&joint(&[JOINT_NAME], &[f64::NAN])), Err(SampleError::NonFinite(_))));
        assert!(matches!(joint_position(&joint(&[], &[f64::INFINITY])), Err(SampleError::NonFinite(_))));
    }

    #[test]
    fn state_carries_every_output_field() {
        let mut sup = Supervisor::new(&ControllerConfig::paper_defaults()).unwrap();
        sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
        sup.update(0.0, 1e-3, 0.0);
        let out = sup.update(0.001, 1e-3, 0.0001);
        let info = CycleInfo {
            cycle: 7,
            rejected_references: 2,
            compute_time_s: 1e-6,
            loop_latency_s: 2e-6,
            refused_joint_states: 3,
            refused_setpoints: 1,
            refused_reference_profiles: 1,
            stalls: 4,
            last_stall_duration_s: 0.75,
        };
        let m = controller_state(Time { sec: 3, nanosec: 5 }, &out, &info);
        assert_eq!(m.header.stamp, Time { sec: 3, nanosec: 5 });
        assert_eq!((m.controller.as_str(), m.mrac_structure.as_str()), ("pole_placement", "relative_degree_3"));
        assert_eq!((m.reference, m.position, m.command), (out.reference_m, out.position_m, out.command_v));
        assert_eq!(m.tracking_error, out.reference_m - out.position_m);
        assert!(m.model_error.is_nan(), "pole placement has no model error");
        assert_eq!(m.theta, out.theta().to_vec());
        assert_eq!((m.cycle, m.rejected_references, m.compute_time, m.loop_latency), (7, 2, 1e-6, 2e-6));
        assert_eq!((m.refused_joint_states, m.refused_setpoints, m.refused_reference_profiles), (3, 1, 1));
        assert_eq!((m.stalls, m.last_stall_duration), (4, 0.75));
        assert!(!m.measurement_timed_out);
        // A timed-out cycle says so.
        let late = sup.update_measured(1.0, 1e-3, 0.0, 0.0);
        assert!(controller_state(Time::default(), &late, &info).measurement_timed_out);
        assert_eq!(late.command_v, 0.0);
        // Filling an existing message gives the same message.
        let mut reused = controller_state(Time::default(), &late, &CycleInfo::default());
        fill_controller_state(&mut reused, Time { sec: 3, nanosec: 5 }, &out, &info);
        assert_eq!(reused.theta, m.theta);
        assert_eq!(format!("{reused:?}"), format!("{m:?}"), "NaN fields compare by text");
    }

    /// ControllerState.msg's theta, rho, adaptation_enabled, reference_model_output and
    /// model_error, law by law, on the paper's sine with the axis held at 0 (so an adapting MRAC
    /// has a model error to adapt on).
    #[test]
    fn adaptive_fields_mean_what_the_msg_says_under_each_law() {
        use crate::params::{ControllerKind, MracStructure};
        let run = |controller, structure| {
            let mut cfg = ControllerConfig::paper_defaults();
            cfg.controller = controller;
            cfg.mrac_structure = structure;
            let mut sup = Supervisor::new(&cfg).unwrap();
            sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
            let states: Vec<ControllerState> = (0..200)
                .map(|k| controller_state(Time::default(), &sup.update(k as f64 * 1e-3, 1e-3, 0.0), &CycleInfo::default()))
                .collect();
            (sup, states)
        };
        for structure in [MracStructure::Paper, MracStructure::RelativeDegree3] {
            let len = if structure == MracStructure::Paper { 4 } else { 6 };
            // Pole placement: θ (and ρ) of the configured structure, held where a switch would start.
            let (sup, pp) = run(ControllerKind::PolePlacement, structure);
            let held = match structure {
                MracStructure::Paper => sup.mrac_paper().theta().to_vec(),
                MracStructure::RelativeDegree3 => sup.mrac_rd3().theta().to_vec(),
            };
            for m in &pp {
                assert_eq!(m.mrac_structure, structure.name());
                assert_eq!(m.theta, held, "{structure:?}: held under pole placement");
                assert_eq!(m.theta.len(), len);
                assert!(!m.adaptation_enabled);
                assert!(m.reference_model_output.is_nan() && m.model_error.is_nan());
                match structure {
                    MracStructure::Paper => assert!(m.rho.is_nan(), "the paper's scheme has no ρ"),
                    MracStructure::RelativeDegree3 => assert_eq!(m.rho, sup.mrac_rd3().rho()),
                }
            }
            // MRAC: the same fields adapt, and the model error is position − model output.
            let (_, mrac) = run(ControllerKind::Mrac, structure);
            let (first, last) = (&mrac[0], &mrac[mrac.len() - 1]);
            assert!(last.adaptation_enabled);
            assert_eq!(last.theta.len(), len);
            assert_ne!(first.theta, last.theta, "{structure:?}: θ adapts under MRAC");
            for m in &mrac {
                assert!(m.reference_model_output.is_finite());
                assert_eq!(m.model_error, m.position - m.reference_model_output);
            }
            match structure {
                MracStructure::Paper => assert!(last.rho.is_nan()),
                MracStructure::RelativeDegree3 => assert!(last.rho.is_finite() && last.rho > 0.0),
            }
        }
    }

    #[test]
    fn reference_profile_round_trip_and_unknown_waveform() {
        let msg = reference_profile_msg(&ReferenceProfile::PAPER_SINE);
        assert_eq!(reference_profile(&msg), Ok(ReferenceProfile::PAPER_SINE));
        let bad = ReferenceProfileMsg { waveform: "square".into(), ..msg };
        assert!(matches!(reference_profile(&bad), Err(ReferenceError::UnknownWaveform(_))));
    }
}

/// A `DrillCycle` goal message as the library's goal (validated by `Supervisor::start_cycle`).
pub fn drill_goal(msg: &DrillCycleGoal) -> DrillGoal {
    DrillGoal {
        surface_position_m: msg.surface_position,
        depth_m: msg.depth,
        feed_rate_m_s: msg.feed_rate,
        approach_clearance_m: msg.approach_clearance,
        rapid_velocity_m_s: msg.rapid_velocity,
        dwell_time_s: msg.dwell_time,
        retract_position_m: msg.retract_position,
        peck_depth_m: msg.peck_depth,
    }
}

/// The action's result message of a finished cycle (`message` empty on success).
pub fn drill_result(result: &DrillResult) -> DrillCycleResult {
    DrillCycleResult {
        success: result.success(),
        message: result.message(),
        depth_reached: result.depth_reached_m,
        depth_error: result.depth_error_m,
        max_overshoot: result.max_overshoot_m,
        feed_rate_ripple: result.feed_rate_ripple_m_s,
        cycle_time: result.cycle_time_s,
    }
}

/// The action's feedback message of one sample.
pub fn drill_feedback(feedback: &DrillFeedback) -> DrillCycleFeedback {
    DrillCycleFeedback {
        phase: feedback.phase.name().to_string(),
        position: feedback.position_m,
        depth_remaining: feedback.depth_remaining_m,
        tracking_error: feedback.tracking_error_m,
        feed_rate: feedback.feed_rate_m_s,
        thrust_estimate: feedback.thrust_estimate_v,
    }
}
