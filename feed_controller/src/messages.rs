//! Conversions between the library's values and the `feed_msgs` message structs, shared by the
//! `feed_controller` node and by `feed_sim`'s bag writer (so an offline bag and a DDS run carry
//! the same fields). No DDS here: `feed_msgs` is plain serde structs.

use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, ReferenceProfile as ReferenceProfileMsg};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;

use crate::reference::{ReferenceError, ReferenceProfile};
use crate::supervisor::{ControllerOutput, Fault};

/// The joint the controller reads on `feed/joint_states`.
pub const JOINT_NAME: &str = "feed_joint";

/// Per-cycle figures the node adds to a [`ControllerOutput`] on `feed/controller_state`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleInfo {
    /// Control cycle counter since start (0 for the first).
    pub cycle: u64,
    /// Profiles and setpoints refused since start.
    pub rejected_references: u64,
    /// Whether the active MRAC law adapts (configuration flag).
    pub adaptation_enabled: bool,
    /// Time spent in `Supervisor::update` [s].
    pub compute_time_s: f64,
    /// Sample receipt → command published [s].
    pub loop_latency_s: f64,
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
    msg.adaptation_enabled = info.adaptation_enabled;
    msg.measurement_timed_out = out.fault == Fault::MeasurementTimeout;
    msg.rejected_references = info.rejected_references;
    msg.cycle = info.cycle;
    msg.compute_time = info.compute_time_s;
    msg.loop_latency = info.loop_latency_s;
}

/// The message a controller publishes on feed/controller_state for one cycle, as feed_sim records
/// it (no timing figures).
pub fn controller_state_msg(stamp: Time, out: &ControllerOutput, cycle: u64, adaptation_enabled: bool) -> ControllerState {
    controller_state(stamp, out, &CycleInfo { cycle, adaptation_enabled, ..CycleInfo::default() })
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
        let info = CycleInfo { cycle: 7, rejected_references: 2, adaptation_enabled: true, compute_time_s: 1e-6, loop_latency_s: 2e-6 };
        let m = controller_state(Time { sec: 3, nanosec: 5 }, &out, &info);
        assert_eq!(m.header.stamp, Time { sec: 3, nanosec: 5 });
        assert_eq!((m.controller.as_str(), m.mrac_structure.as_str()), ("pole_placement", "relative_degree_3"));
        assert_eq!((m.reference, m.position, m.command), (out.reference_m, out.position_m, out.command_v));
        assert_eq!(m.tracking_error, out.reference_m - out.position_m);
        assert!(m.model_error.is_nan(), "pole placement has no model error");
        assert_eq!(m.theta, out.theta().to_vec());
        assert_eq!((m.cycle, m.rejected_references, m.compute_time, m.loop_latency), (7, 2, 1e-6, 2e-6));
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

    #[test]
    fn reference_profile_round_trip_and_unknown_waveform() {
        let msg = reference_profile_msg(&ReferenceProfile::PAPER_SINE);
        assert_eq!(reference_profile(&msg), Ok(ReferenceProfile::PAPER_SINE));
        let bad = ReferenceProfileMsg { waveform: "square".into(), ..msg };
        assert!(matches!(reference_profile(&bad), Err(ReferenceError::UnknownWaveform(_))));
    }
}
