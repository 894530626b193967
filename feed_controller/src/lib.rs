//! The feed axis controllers of the paper, as a plain library: no DDS, no async, no allocation in
//! the per-step path.
//!
//! - [`design`]: the design functions (controllability, Ackermann, the reduced-order observer of
//!   Section 2.2, reference gain, zero-order-hold discretisation), pure and tested against the paper.
//! - [`law`]: the control laws, each a small state machine with `update` per sample:
//!   pole placement + reduced-order observer (Section 2) and MRAC (Section 3, two structures).
//! - [`reference`]: the reference generator (hold, step, ramp, sine) with analytic derivatives, and
//!   moves through [`trajectory`], the one jerk-limited S-curve generator of every reference.
//! - [`drill`]: the drill cycle (approach, feed with pecks, dwell, retract): goal validation,
//!   phases, feedback, result, faults; run by the supervisor.
//! - [`supervisor`]: what a node runs each cycle: reference, active law, saturation, bumpless switching.
//! - [`messages`]: conversions to and from the `feed_msgs` structs (ControllerState, ReferenceProfile,
//!   JointState), shared by the node and feed_sim.
//! - [`sample_gate`]: the plausibility check every measurement passes before a law sees it.
//! - [`params`]: the feed_controller parameter table and the validated configuration built from it.
//! - `node` (feature `node`): the feed_controller ROS 2 node around the supervisor.
//!
//! Units: the boundary of this crate is SI (metres, volts, seconds), as on the topics. The laws work
//! in the paper's units (millimetres, volts) so that their gains and adaptive parameters read like
//! the paper's numbers; the supervisor converts.

// `!(x > 0.0)` is deliberate throughout: it rejects NaN together with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod design;
pub mod drill;
pub mod law;
pub mod messages;
#[cfg(feature = "node")]
pub mod node;
pub mod params;
pub mod reference;
pub mod sample_gate;
pub mod supervisor;
pub mod trajectory;

pub use params::{ConfigError, ControllerConfig, ControllerKind, MracStructure, PARAMS};
pub use reference::{ReferenceError, ReferenceProfile, Stroke, Waveform};
pub use supervisor::{ControllerOutput, Fault, Supervisor};
