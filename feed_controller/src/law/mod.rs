//! The control laws. Each works in the paper's units (position in mm, command in V) and follows the
//! same small lifecycle, like a ros2_control controller: built once from a validated configuration
//! (all design and allocation there), then `update` per sample (pure arithmetic, never panics).

pub mod mrac;
pub mod pole_placement;

/// The reference at one sample, in mm, with its analytic derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceMm {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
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
}
