//! The control laws. Each works in the paper's units (position in mm, command in V) and follows the
//! same small lifecycle, like a ros2_control controller: built once from a validated configuration
//! (all design and allocation there), then `update` per sample (pure arithmetic, never panics).

pub mod friction_compensation;
pub mod mrac;
pub mod pole_placement;
pub mod reversal_kick;
pub mod thrust_compensation;

/// The reference at one sample, in mm, with its analytic derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceMm {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
    /// The reference where a feed-forward acts (half a period plus any compensated delay later),
    /// filled by the supervisor; zero (no feed-forward) when built with `..Default::default()`.
    pub feedforward: FeedforwardReference,
}

/// The reference a feed-forward uses, in mm: the state `[r, ṙ, r̈]` at `t + δ` (the instant
/// the command takes effect, compared with the state predicted there), and velocity,
/// acceleration and jerk at `t + δ + Ts/2` for the plant's inverse (the held command acts on
/// average at the middle of its period).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeedforwardReference {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
    pub mid_velocity: f64,
    pub mid_acceleration: f64,
    pub mid_jerk: f64,
}

/// What a law reports for one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput {
    /// The law's command before saturation [V].
    pub command_v: f64,
    /// Estimated (or filtered) velocity [mm/s] and acceleration [mm/s²] of the platform.
    pub velocity_mm_s: f64,
    pub acceleration_mm_s2: f64,
    /// Reference-model output ym [mm]; NaN for laws without a reference model.
    pub reference_model_mm: f64,
}

/// The most missing periods a gap may span for the laws to be advanced over it
/// ([`ControlLaw::bridge`]). Lost or reordered samples leave gaps of a few periods (10 in a row
/// at 10 % loss: once in 10¹⁰); a longer one is a stalled loop, after which the drive's command
/// is not known to have held (its watchdog zeroes it: 50 ms for feed_plant_sim; after a stall
/// of this process its answers may not have arrived at all) and a prediction under the held
/// command runs away: a node test saw a 57-period bridge under a held 10 V make the velocity
/// estimate 1.8 m/s of an axis that had not moved. Such a gap is taken as one step, as before,
/// and beyond `measurement_timeout_s` the laws restart from the measurement.
pub const MAX_BRIDGED_PERIODS: u32 = 10;

/// The lifecycle every law shares.
pub trait ControlLaw {
    /// One sample: measured position `y_mm`, reference `r`. Returns the unsaturated command.
    fn update(&mut self, y_mm: f64, r: &ReferenceMm) -> LawOutput;

    /// The command actually applied to the plant this sample, after saturation and bumpless
    /// transfer. Observers and regressor filters integrate this one, not their own wish, so nothing
    /// winds up while the command saturates or while another law is in charge.
    fn applied(&mut self, u_applied_v: f64, saturated: bool);

    /// Brings the law's internal states to the plant as it is now (position `y_mm`, velocity and
    /// acceleration estimates, last applied command), for a start or a bumpless switch to this law.
    fn align(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, u_v: f64);

    /// Samples were lost: `missing` periods passed between the last sample and this one (`y_mm`,
    /// `r`). The last applied command held over its own period, then the drive applied `gap_v`
    /// (net, as in [`ControlLaw::applied`]) over the missing ones: the command planned for them
    /// (the supervisor's [`ControllerOutput::planned_command_v`](crate::supervisor::ControllerOutput)),
    /// or the last command again when the drive holds it. Before this sample's `update`, advances
    /// every internal state (observers, reference model, regressor filters, integrators) over the
    /// missing periods under those commands, the measured position and the reference moving
    /// linearly from the last sample to this one: the law's discretisation for the real interval
    /// (zero-order hold on the command, first-order hold on the sampled signals), taken as
    /// `missing` steps of the one-period one, so the following `update` takes the last period as
    /// usual. Nothing adapts over the gap (no measurement was there to adapt on). Does nothing
    /// when the law has no step pending (not started, just aligned).
    fn bridge(&mut self, missing: u32, y_mm: f64, r: &ReferenceMm, gap_v: f64);
}

/// The fraction `i / n` of the way from `then` to `now`.
pub(crate) fn interpolate(then: f64, now: f64, i: u32, n: u32) -> f64 {
    then + (now - then) * (i as f64 / n as f64)
}

/// [`ControlLaw::bridge`] for a law whose every state follows the sampled signals: its own
/// `update` and `applied` over each missing period, the position and the reference moving
/// linearly from the last sample's (`from`: y, r [mm]) to this one's, `gap_v` applied. The law
/// keeps its adaptation off meanwhile.
pub(crate) fn step_over_gap<L: ControlLaw>(law: &mut L, missing: u32, from: (f64, f64), y_mm: f64, r: &ReferenceMm, gap_v: f64) {
    let ((y_then, r_then), n) = (from, missing + 1);
    for i in 1..n {
        let between = ReferenceMm { position: interpolate(r_then, r.position, i, n), ..*r };
        law.update(interpolate(y_then, y_mm, i, n), &between);
        law.applied(gap_v, false);
    }
}
