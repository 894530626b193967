//! The `feed_controller` parameter table and the validated configuration built from it.
//!
//! [`ControllerConfig::from_params`] checks the whole set (each value's range is checked by
//! `feed_params`; the rules between parameters here) and does all the design (Ackermann, the
//! observer, the discretisations, the MRAC filters), so a node swaps in a new configuration between
//! two cycles at no cost to the loop. A rejected set changes nothing.

use feed_model::{FeedModel, Millimetre};
use feed_params::spec::{array, choice, double, flag, integer};
use feed_params::{ParamError, ParamSet, ParamTable, Range, Value};

use crate::design::{Complex, DesignError, PlantModel};
use crate::law::friction_compensation::{FrictionCompensationConfig, FrictionCompensationMode};
use crate::law::thrust_compensation::ThrustCompensationConfig;
use crate::law::mrac::{rd3_matching_parameters, AdaptationLaw, GuardFallback, LeastSquaresConfig, MracConfigError, MracPaperConfig, MracRd3Config, DEFAULT_THETA_NORM_MAX, MRAC_THETA_CAPACITY};
use crate::law::pole_placement::{ObserverKind, PolePlacementDesign, PolePlacementExtensions};
use crate::drill::DrillConfig;
use crate::reference::{ReferenceError, ReferenceProfile, Stroke};
use crate::sample_gate::{reachable_motion, SampleLimits};
use crate::trajectory::Limits;

/// Which law drives the axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    PolePlacement,
    Mrac,
}

impl ControllerKind {
    /// The parameter value (and the `controller` field of ControllerState).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::PolePlacement => "pole_placement",
            ControllerKind::Mrac => "mrac",
        }
    }
    pub fn from_name(name: &str) -> Option<ControllerKind> {
        match name {
            "pole_placement" => Some(ControllerKind::PolePlacement),
            "mrac" => Some(ControllerKind::Mrac),
            _ => None,
        }
    }
}

/// Which MRAC structure `controller = mrac` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MracStructure {
    /// The paper's scheme as written (Eq. 17–22).
    Paper,
    /// A direct MRAC for the position plant's true relative degree 3.
    RelativeDegree3,
}

impl MracStructure {
    pub fn name(self) -> &'static str {
        match self {
            MracStructure::Paper => "paper",
            MracStructure::RelativeDegree3 => "relative_degree_3",
        }
    }
    pub fn from_name(name: &str) -> Option<MracStructure> {
        match name {
            "paper" => Some(MracStructure::Paper),
            "relative_degree_3" => Some(MracStructure::RelativeDegree3),
            _ => None,
        }
    }
    /// Number of adaptive parameters θ.
    pub fn theta_len(self) -> usize {
        match self {
            MracStructure::Paper => 4,
            MracStructure::RelativeDegree3 => 6,
        }
    }
}

const POLE_RE: Range = Range::DoubleArray { min_len: 3, max_len: 3, min: -1e6, max: 0.0 };
const POLE_IM: Range = Range::DoubleArray { min_len: 3, max_len: 3, min: -1e6, max: 1e6 };
const OBS_RE: Range = Range::DoubleArray { min_len: 2, max_len: 2, min: -1e6, max: 0.0 };
const OBS_IM: Range = Range::DoubleArray { min_len: 2, max_len: 2, min: -1e6, max: 1e6 };
const POSITIVE: Range = Range::DoubleAbove { min: 0.0, max: 1e9 };

/// The parameter table of the `feed_controller` node. Every row can change while the node runs:
/// a change is validated as a whole set and re-designs what it affects (bumplessly).
pub static PARAMS: ParamTable = ParamTable {
    node: "feed_controller",
    params: &[
        choice("controller", "pole_placement", &["pole_placement", "mrac"],
            "Control law driving the axis: pole placement with reduced-order observer (Section 2) or MRAC (Section 3). Switchable while running, bumplessly; drill cycles run under pole_placement (a goal under mrac, or a switch to it while a cycle runs, is refused)."),
        double("rate_hz", 1000.0, Range::DoubleAbove { min: 0.0, max: 20000.0 }, "Hz",
            "Control loop rate; the observer and MRAC filters are discretised for it (changing it re-designs them)."),
        feed_model::params::COMMAND_LIMIT_V,
        feed_model::params::GAIN,
        feed_model::params::A1,
        feed_model::params::A0,
        array("pole_placement.poles_real", &[-150.0, -150.0, -750.0], POLE_RE, "rad/s",
            "Real parts of the three closed-loop poles (all < 0); the paper's −150 ± 157.35j, −750 give ≤ 5 % overshoot."),
        array("pole_placement.poles_imag", &[157.35, -157.35, 0.0], POLE_IM, "rad/s",
            "Imaginary parts of the closed-loop poles, paired with poles_real; complex poles in conjugate pairs."),
        array("observer.poles_real", &[-200.0, -200.0], OBS_RE, "rad/s",
            "Real parts of the two reduced-order observer poles (all < 0); the paper's (λ+200)²."),
        array("observer.poles_imag", &[0.0, 0.0], OBS_IM, "rad/s",
            "Imaginary parts of the observer poles (0 or a conjugate pair)."),
        flag("pole_placement.feedforward", false,
            "Add reference feed-forward K·x_ref plus the plant's inverse (r⃛ + a1·r̈ + a0·ṙ)/gain, evaluated at t + Ts/2 (+ delay_compensation_s). Off reproduces the paper (4.83 mm on its 2 Hz sine)."),
        choice("observer.kind", "reduced_order", &["reduced_order", "extended_state"],
            "State observer of pole placement: the paper's reduced-order observer, or an extended-state observer that also estimates a lumped input disturbance (friction, thrust, model error) which the law cancels."),
        array("observer.eso_poles_real", &[-1500.0, -1500.0, -1500.0], POLE_RE, "rad/s",
            "Real parts of the three extended-state observer poles (all < 0); (λ+1500)³ reaches 0.03 mm on the paper's sine with friction."),
        array("observer.eso_poles_imag", &[0.0, 0.0, 0.0], POLE_IM, "rad/s",
            "Imaginary parts of the extended-state observer poles (0 or conjugate pairs)."),
        double("observer.hold_deadband_m", 0.0, Range::Double { min: 0.0, max: 0.01 }, "m",
            "Extended-state observer: while the reference holds still and |r − y| is within this band, the disturbance estimate is held, so an axis held by static friction does not hunt around the setpoint (0 = off)."),
        flag("pole_placement.integral", false,
            "Integral action on y − r (anti-windup: frozen on saturated samples, bounded by command_limit_v); the feedback is re-placed with the extra pole pole_placement.integral_pole."),
        double("pole_placement.integral_pole", -100.0, Range::Double { min: -1e5, max: 0.0 }, "rad/s",
            "The fourth closed-loop pole integral action adds (< 0)."),
        choice("friction_compensation.mode", "off", &["off", "fixed", "adaptive"],
            "Friction compensation for every law: sign from the reference velocity one sample ahead (ties at 0 by the acceleration's sign); fixed = Coulomb + Stribeck of the amplitudes below; adaptive = Coulomb amplitude learnt online within [0, friction_compensation.max_v]."),
        double("friction_compensation.coulomb_v", 0.2, Range::Double { min: 0.0, max: 10.0 }, "V",
            "Coulomb amplitude (fixed mode; start value of the adaptive one), input-referred."),
        double("friction_compensation.stribeck_v", 0.1, Range::Double { min: 0.0, max: 10.0 }, "V",
            "Stribeck excess at rest (adaptive mode scales it with the learnt Coulomb amplitude)."),
        double("friction_compensation.stribeck_velocity_m_s", 0.005, Range::DoubleAbove { min: 0.0, max: 10.0 }, "m/s",
            "Stribeck velocity v_s of e^{−(v/v_s)²}."),
        double("friction_compensation.adaptation_rate", 20.0, Range::Double { min: 0.0, max: 1e5 }, "1/s",
            "Adaptive mode: rate γ of F̂c' = γ·σ·sgn(v_ref), σ the ESO's residual disturbance [V] (or the position gain times the tracking/model error)."),
        double("friction_compensation.max_v", 2.0, Range::Double { min: 0.0, max: 10.0 }, "V",
            "Adaptive mode: upper bound of the learnt Coulomb amplitude."),
        double("friction_compensation.reversal_kick", 0.0, Range::Double { min: 0.0, max: 50.0 }, "× breakaway",
            "Pole placement: where the reference's velocity reverses, a jerk pulse through the reversal of this many times the compensated breakaway (in volts, via the plant inverse; framed so that position, velocity and acceleration are back after four periods), and the compensation of that period the average friction over it; a reversal then does not stick whatever the observer's chatter (0 = off)."),
        double("delay_compensation_s", 0.0, Range::Double { min: 0.0, max: 0.05 }, "s",
            "Known command delay (sample to the drive applying it) the controller predicts over; 0 = none. Must be below one period."),
        flag("planned_command", true,
            "Send with each command the one planned for the next period (the law run one period ahead on the position its observer predicts), which a drive applies when that period's sample or answer is lost, instead of holding the last command; the laws take it as applied over a gap. Off: the drive holds, and so do the laws."),
        double("stroke.min_m", -0.1, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Lower end of the allowed travel; profiles and setpoints leaving [min, max] are refused."),
        double("stroke.max_m", 0.1, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Upper end of the allowed travel (must exceed stroke.min_m)."),
        double("limits.max_velocity_m_s", Limits::DEFAULT.max_velocity_m_s, Range::DoubleAbove { min: 0.0, max: 100.0 }, "m/s",
            "Velocity limit of every reference: setpoints and the drill cycle's moves cruise at most at it, profiles whose peak velocity exceeds it are refused (the paper's 2 Hz, 50 mm sine peaks at 0.63 m/s)."),
        double("limits.max_acceleration_m_s2", Limits::DEFAULT.max_acceleration_m_s2, Range::DoubleAbove { min: 0.0, max: 1e5 }, "m/s²",
            "Acceleration limit of every reference (the paper's sine: 7.9 m/s²)."),
        double("limits.max_jerk_m_s3", Limits::DEFAULT.max_jerk_m_s3, Range::DoubleAbove { min: 0.0, max: 1e8 }, "m/s³",
            "Jerk limit of every reference: moves are jerk-limited S-curves (the paper's sine: 99 m/s³)."),
        double("drill.approach_clearance_m", DrillConfig::DEFAULT.approach_clearance_m, Range::DoubleAbove { min: 0.0, max: 1.0 }, "m",
            "Drill cycle: where the rapid approach stops before the surface when the goal's approach_clearance is 0; pecks retract to it."),
        double("drill.max_thrust_v", DrillConfig::DEFAULT.max_thrust_v, Range::DoubleAbove { min: 0.0, max: 100.0 }, "V",
            "Drill cycle: the thrust estimate (the load beyond the nominal friction: the extended-state observer's input disturbance plus the thrust compensation plus what adaptive friction compensation learnt beyond its amplitude), its 10 ms mean while feeding or dwelling, beyond this aborts the cycle and retracts (a jammed or broken bit)."),
        double("drill.max_following_error_m", DrillConfig::DEFAULT.max_following_error_m, Range::DoubleAbove { min: 0.0, max: 1.0 }, "m",
            "Drill cycle: |r − y| beyond this aborts the cycle and retracts."),
        double("drill.max_saturation_s", DrillConfig::DEFAULT.max_saturation_s, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s",
            "Drill cycle: a command saturated longer than this without a break aborts the cycle and retracts."),
        double("drill.in_position_m", DrillConfig::DEFAULT.in_position_m, Range::DoubleAbove { min: 0.0, max: 0.1 }, "m",
            "Drill cycle: the retract is complete (and cycle_time taken) once the reference is at retract_position and |r − y| is within this."),
        double("drill.settle_timeout_s", DrillConfig::DEFAULT.settle_timeout_s, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s",
            "Drill cycle: with the reference at rest at retract_position this long, the cycle ends even if |r − y| stays above drill.in_position_m (the paper's observer leaves the axis up to 0.6 mm short against static friction)."),
        flag("drill.preempt", DrillConfig::DEFAULT.preempt,
            "Drill cycle: a new goal while one runs preempts it (the running one ends as aborted, the new one starts from where the axis is) instead of being rejected. Off by default: a robot cell's second goal during a hole is more likely a sequencing error than an intent, and preempting in the material would start the new approach from inside the hole."),
        double("drill.feedback_rate_hz", DrillConfig::DEFAULT.feedback_rate_hz, Range::DoubleAbove { min: 0.0, max: 1000.0 }, "Hz",
            "Drill cycle: rate of the action's feedback messages."),
        flag("drill.thrust_compensation", false,
            "Drill cycle: cancel the drilling thrust with the regenerative chip model while the cycle cuts (the controller cuts its own copy of the hole's bottom with the measured positions; thrust learnt while feeding, faded with the chip in the dwell; the friction compensation's adaptation held meanwhile). Without it the ESO alone leaves the feed to chatter against the chip's stiffness. Takes effect from the next goal; drill.yaml turns it on."),
        double("drill.spindle_speed_rpm", 600.0, Range::DoubleAbove { min: 0.0, max: 1e6 }, "rpm",
            "Drill cycle, thrust compensation: the spindle speed (each lip cuts the chip the previous one left 60 / (rpm · lips) s earlier); set it to the spindle's."),
        integer("drill.cutting_lips", 2, 1, 16, "", "Drill cycle, thrust compensation: cutting lips of the drill (2: a twist drill)."),
        double("drill.thrust_feed_exponent", 0.8, Range::Double { min: 0.0, max: 3.0 }, "1",
            "Drill cycle, thrust compensation: n of thrust ∝ chip^n (Shaw and Oxford's drilling thrust relation: 0.8)."),
        double("drill.thrust_adaptation_rate", 20.0, Range::Double { min: 0.0, max: 1e5 }, "1/s",
            "Drill cycle, thrust compensation: γ of the learnt thrust, driven by the extended-state observer's residual while feeding."),
        double("measurement_timeout_s", 0.1, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s",
            "A measurement older than this commands 0 V and raises the fault flag."),
        double("plausibility.position_margin_m", 0.01, Range::Double { min: 0.0, max: 10.0 }, "m",
            "A feed/joint_states position outside [stroke.min_m − margin, stroke.max_m + margin] is refused (counted in ControllerState.refused_joint_states; no command answers it)."),
        double("plausibility.velocity_max_m_s", 0.0, Range::Double { min: 0.0, max: 1e4 }, "m/s",
            "A sample implying a faster motion since the last accepted one is refused; 0 = the fastest the model can reach within command_limit_v (command limit times the L1 norm of the speed loop's impulse response: 7.1 m/s for the paper's model)."),
        double("plausibility.acceleration_max_m_s2", 0.0, Range::Double { min: 0.0, max: 1e7 }, "m/s²",
            "A sample deviating from the constant-velocity prediction by more than this acceleration allows is refused; 0 = the model's reachable acceleration within command_limit_v (1330 m/s² for the paper's model)."),
        double("plausibility.position_noise_m", 1e-5, Range::Double { min: 0.0, max: 0.01 }, "m",
            "Measurement noise and quantisation the motion checks tolerate."),
        double("plausibility.stamp_lead_max_s", 0.05, Range::Double { min: 0.0, max: 3600.0 }, "s",
            "A sample's stamp may advance at most this much more than the node's clock did since the last accepted sample (a stamp 1000 s in the future is refused, a source paused 5 s is not)."),
        double("plausibility.resync_samples", 10.0, Range::Double { min: 1.0, max: 1e6 }, "1",
            "This many refused samples in a row that agree with each other (a source clock that stepped back, an axis that really moved) are accepted as the new truth; the controller's timeline continues without a jump."),
        double("bumpless.transfer_time_s", 0.05, Range::Double { min: 0.0, max: 10.0 }, "s",
            "Time constant of the decaying offset that removes the command difference at a controller switch or re-tune (0 = none)."),
        choice("mrac.structure", "relative_degree_3", &["paper", "relative_degree_3"],
            "MRAC structure: the paper's scheme as written (relative degree 2) or a direct MRAC for the plant's true relative degree 3."),
        flag("mrac.adaptation_enabled", true, "Adapt θ (false freezes it where it is)."),
        choice("mrac.adaptation_law", "gradient", &["gradient", "least_squares"],
            "Relative-degree-3 MRAC adaptation: the normalised gradient law, or recursive least squares on the direct input-error model Wm·u = θᵀ[y, Wm·ω1, Wm·y, Wm·ω2] (the paper's future work)."),
        flag("mrac.friction_regressor", false,
            "Least squares: three Coulomb regressors Wm·g, Wm·(α/Λ)·g with g = sgn(ẏm) (hard sign of the reference-model velocity); the command adds the same terms."),
        double("mrac.ls.forgetting_per_ms", 0.995, Range::Double { min: 0.5, max: 1.0 }, "1/ms",
            "Least squares: forgetting factor per millisecond (0.995 ≈ 0.2 s memory), rescaled to the loop rate."),
        double("mrac.ls.trace_max", 6.0, POSITIVE, "1",
            "Least squares: bound on trace(P) in parameter-scaled coordinates (P(0) = I)."),
        double("mrac.ls.dead_zone_v", 0.02, Range::Double { min: 0.0, max: 10.0 }, "V",
            "Least squares: prediction errors below this do not update θ (quantisation noise)."),
        double("mrac.ls.c0_min", 2.0, POSITIVE, "V/mm",
            "Least squares: projection of c0 onto [c0_min, c0_max] (from θ(0) = 0, c0 > 0 is what makes the command non-zero)."),
        double("mrac.ls.c0_max", 100.0, POSITIVE, "V/mm",
            "Least squares: upper end of the c0 projection."),
        double("mrac.guard.model_error_max_m", 0.02, Range::Double { min: 0.0, max: 10.0 }, "m",
            "Divergence guard: |y − ym| above this (or a non-finite θ) falls back (mrac.guard.fallback) and reports it; 0 = off."),
        choice("mrac.guard.fallback", "warm_start", &["warm_start", "gradient"],
            "What the guard falls back to: least squares restarted from the warm-start parameters θ* of the nominal model, or the gradient law (from θ*)."),
        array("mrac.theta_initial", &[], Range::DoubleArray { min_len: 0, max_len: MRAC_THETA_CAPACITY, min: -1e6, max: 1e6 }, "",
            "Initial adaptive parameters θ(0) for a warm start: empty = zeros, else 4 values (paper) or 6 (relative_degree_3)."),
        double("mrac.reference_model.a1", 600.0, POSITIVE, "1/s",
            "Reference model M(s) = a0/(s² + a1·s + a0) (Eq. 17): coefficient of s."),
        double("mrac.reference_model.a0", 108900.0, POSITIVE, "1/s²",
            "Reference model M(s): constant term (= ωn²; 108900 gives ωn = 330 rad/s)."),
        double("mrac.paper.lambda", 10.0, POSITIVE, "1/s",
            "Paper scheme: pole λ of the filters bλ/(s+λ) on the command and the position."),
        double("mrac.paper.b_lambda", 10.0, POSITIVE, "1/s",
            "Paper scheme: gain bλ of those filters."),
        double("mrac.paper.a", 300.0, POSITIVE, "1/s",
            "Paper scheme: zero of L(s) = s + a that makes M·L strictly positive real (needs 0 < a < mrac.reference_model.a1)."),
        double("mrac.paper.adaptation_gain", 0.3, POSITIVE, "",
            "Paper scheme: gradient adaptation gain g (Eq. 22); ≥ 1 drifts into a saturated limit cycle."),
        double("mrac.rd3.filter_pole", 300.0, POSITIVE, "rad/s",
            "Relative-degree-3 MRAC: double pole of the regressor filter Λ = (s + p)²."),
        double("mrac.rd3.model_pole", 1000.0, POSITIVE, "rad/s",
            "Relative-degree-3 MRAC: extra reference-model pole, Wm = M(s)·p/(s + p)."),
        array("mrac.rd3.adaptation_gains", &[0.2, 20.0, 20.0, 0.2, 0.2, 0.2],
            Range::DoubleArray { min_len: 6, max_len: 6, min: 0.0, max: 1e9 }, "",
            "Relative-degree-3 MRAC: diagonal of the adaptation gain Γ, one per θ component (> 0)."),
        double("mrac.rd3.rho_gain", 2.0, POSITIVE, "",
            "Relative-degree-3 MRAC: adaptation gain γ of the high-frequency-gain estimate ρ."),
        double("mrac.rd3.rho_initial", 0.03224, POSITIVE, "",
            "Relative-degree-3 MRAC: initial ρ (true value kp/km ≈ 0.0645; the default is half of it)."),
        flag("mrac.rd3.warm_start_from_model",  true,
            "Relative-degree-3 MRAC: when mrac.theta_initial is empty, start from the exact matching parameters θ*, ρ* of the nominal model (model.*), so a switch to MRAC does not begin with a long adaptive transient; false = the paper's θ(0) = 0."),
        double("mrac.leakage", 0.0, Range::Double { min: 0.0, max: 1e6 }, "1/s",
            "σ-modification: θ̇ gets −σ·Γ·θ (robustness against drift at some cost in accuracy; 0 = off)."),
        double("mrac.theta_norm_max", DEFAULT_THETA_NORM_MAX, POSITIVE, "",
            "Projection radius: θ is kept inside ‖θ‖ ≤ this value (far above the nominal values; only stops drift)."),
        choice("reference.waveform", "", &["", "hold", "step", "ramp", "sine"],
            "Reference profile followed from the first sample (\"\" = none: hold the first measured position); feed/reference_profile and feed/setpoint replace it."),
        double("reference.amplitude", 0.0, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Initial profile: amplitude (step height, ramp travel, sine amplitude), as the ReferenceProfile field."),
        double("reference.frequency", 0.0, Range::Double { min: 0.0, max: 10000.0 }, "Hz",
            "Initial profile: sine frequency (ignored by the other waveforms)."),
        double("reference.offset", 0.0, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Initial profile: offset added to the waveform (the hold position)."),
        double("reference.phase", 0.0, Range::Double { min: -1000.0, max: 1000.0 }, "rad",
            "Initial profile: sine phase at the profile's start."),
        double("reference.duration", 0.0, Range::Double { min: 0.0, max: 1e6 }, "s",
            "Initial profile: ramp time, or for a sine the time after which it holds (0 = forever)."),
        feed_params::scheduling::CPU_AFFINITY,
        feed_params::scheduling::THREAD_PRIORITY,
    ],
};

/// Why a parameter set was refused. Nothing changes when it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{name}: {reason}")]
    Invalid { name: &'static str, reason: String },
    #[error("parameter set of node '{0}' given to feed_controller")]
    WrongTable(&'static str),
    #[error("pole placement design failed: {0}")]
    Design(#[from] DesignError),
    #[error("MRAC configuration rejected: {0}")]
    Mrac(#[from] MracConfigError),
    /// A single value's type or range (from `feed_params`), as its message.
    #[error("{0}")]
    Param(String),
}

/// Everything the supervisor needs, validated and designed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    pub controller: ControllerKind,
    pub mrac_structure: MracStructure,
    pub rate_hz: f64,
    /// `1 / rate_hz` [s].
    pub period_s: f64,
    /// The nominal model (its command limit is the controller's clamp), in the laws' unit (mm):
    /// the tables' SI model converted once, here.
    pub model: PlantModel,
    pub pole_placement: PolePlacementDesign,
    pub mrac_paper: MracPaperConfig,
    pub mrac_rd3: MracRd3Config,
    pub stroke: Stroke,
    pub measurement_timeout_s: f64,
    pub bumpless_transfer_time_s: f64,
    pub friction_compensation: FrictionCompensationConfig,
    /// Known command delay the laws predict over [s].
    pub delay_compensation_s: f64,
    /// Each command carries the one planned for the next period, which the drive applies over
    /// lost samples (`planned_command`).
    pub planned_command: bool,
    /// What a measurement must satisfy to be believed (`plausibility.*`).
    pub sample_limits: SampleLimits,
    /// Motion limits of every reference.
    pub limits: Limits,
    /// The drill cycle's bounds and defaults.
    pub drill: DrillConfig,
    /// The drill cycle's thrust compensation (`drill.thrust_compensation`, …).
    pub thrust_compensation: ThrustCompensationConfig,
}

impl From<ParamError> for ConfigError {
    fn from(e: ParamError) -> ConfigError {
        ConfigError::Param(e.to_string())
    }
}

fn invalid(name: &'static str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { name, reason: reason.into() }
}

/// The parameter format's pole set (real parts and imaginary parts, two arrays) as the complex
/// poles the design takes: the only place the two meet.
fn poles<const N: usize>(set: &ParamSet, re_name: &'static str, im_name: &'static str) -> Result<[Complex<f64>; N], ConfigError> {
    let (re, im) = (set.f64s(re_name), set.f64s(im_name));
    if re.len() != N {
        return Err(invalid(re_name, format!("needs {N} values, got {}", re.len())));
    }
    if im.len() != N {
        return Err(invalid(im_name, format!("needs {N} values (one per entry of {re_name}), got {}", im.len())));
    }
    if let Some(p) = re.iter().find(|p| !(**p < 0.0)) {
        return Err(invalid(re_name, format!("every pole must be stable (real part < 0), got {p}")));
    }
    Ok(std::array::from_fn(|i| Complex::new(re[i], im[i])))
}

impl ControllerConfig {
    /// The defaults of [`PARAMS`], designed.
    pub fn paper_defaults() -> ControllerConfig {
        match ControllerConfig::from_params(&ParamSet::defaults(&PARAMS)) {
            Ok(cfg) => cfg,
            Err(e) => unreachable!("the default parameters must design: {e}"),
        }
    }

    /// Validates the whole parameter set and designs every law from it.
    pub fn from_params(set: &ParamSet) -> Result<ControllerConfig, ConfigError> {
        if set.table().node != PARAMS.node {
            return Err(ConfigError::WrongTable(set.table().node));
        }
        let controller = ControllerKind::from_name(set.str("controller"))
            .ok_or_else(|| invalid("controller", "use pole_placement or mrac"))?;
        let mrac_structure = MracStructure::from_name(set.str("mrac.structure"))
            .ok_or_else(|| invalid("mrac.structure", "use paper or relative_degree_3"))?;
        let rate_hz = set.f64("rate_hz");
        if !(rate_hz > 0.0) {
            return Err(invalid("rate_hz", "must be > 0"));
        }
        let period_s = 1.0 / rate_hz;
        let model: PlantModel = FeedModel::from_params(set)
            .map_err(|e| ConfigError::Invalid { name: e.name, reason: e.reason })?
            .in_unit::<Millimetre>();
        let pole_placement = PolePlacementDesign::new(
            model,
            poles::<3>(set, "pole_placement.poles_real", "pole_placement.poles_imag")?,
            poles::<2>(set, "observer.poles_real", "observer.poles_imag")?,
            period_s,
            set.bool("pole_placement.feedforward"),
        )?;
        let observer_kind = ObserverKind::from_name(set.str("observer.kind"))
            .ok_or_else(|| invalid("observer.kind", "use reduced_order or extended_state"))?;
        let delay_compensation_s = set.f64("delay_compensation_s");
        if !(delay_compensation_s >= 0.0 && delay_compensation_s < period_s) {
            return Err(invalid(
                "delay_compensation_s",
                format!("{delay_compensation_s} s: must be ≥ 0 and below one period ({period_s} s at rate_hz = {rate_hz})"),
            ));
        }
        let command_limit = model.command_limit_v;
        let pole_placement = pole_placement.with_extensions(PolePlacementExtensions {
            observer_kind,
            eso_poles: poles::<3>(set, "observer.eso_poles_real", "observer.eso_poles_imag")?,
            integral: set.bool("pole_placement.integral"),
            integral_pole: {
                let p = set.f64("pole_placement.integral_pole");
                if !(p < 0.0) {
                    return Err(invalid("pole_placement.integral_pole", format!("{p}: must be < 0 (a stable pole)")));
                }
                p
            },
            integral_limit_v: command_limit,
            delay_s: delay_compensation_s,
            hold_deadband_mm: set.f64("observer.hold_deadband_m") * 1000.0,
        })?;
        let friction_compensation = FrictionCompensationConfig {
            mode: FrictionCompensationMode::from_name(set.str("friction_compensation.mode"))
                .ok_or_else(|| invalid("friction_compensation.mode", "use off, fixed or adaptive"))?,
            coulomb_v: set.f64("friction_compensation.coulomb_v"),
            stribeck_v: set.f64("friction_compensation.stribeck_v"),
            stribeck_velocity_mm_s: set.f64("friction_compensation.stribeck_velocity_m_s") * 1000.0,
            adaptation_rate: set.f64("friction_compensation.adaptation_rate"),
            max_v: set.f64("friction_compensation.max_v"),
            reversal_kick: set.f64("friction_compensation.reversal_kick"),
        };
        if friction_compensation.mode == FrictionCompensationMode::Adaptive && friction_compensation.coulomb_v > friction_compensation.max_v {
            return Err(invalid("friction_compensation.coulomb_v", "the adaptive start value must not exceed friction_compensation.max_v"));
        }
        // The discrete observer must be stable at this rate (ZOH keeps stable poles stable, but a
        // pole far beyond the sampling rate gives an observer that is ill-conditioned numerically).
        let fastest = pole_placement
            .observer_poles
            .iter()
            .chain(&pole_placement.poles)
            .chain(&pole_placement.extensions.eso_poles)
            .fold(0.0f64, |m, p| m.max(-p.re));
        if fastest * period_s > 10.0 {
            return Err(invalid(
                "rate_hz",
                format!("{rate_hz} Hz is too slow for a pole at −{fastest} rad/s: need |pole|·period ≤ 10"),
            ));
        }

        let stroke = Stroke::new(set.f64("stroke.min_m"), set.f64("stroke.max_m")).map_err(|e| match e {
            ReferenceError::BadStroke { .. } => invalid("stroke.max_m", "must be greater than stroke.min_m"),
            other => invalid("stroke.min_m", other.to_string()),
        })?;

        let theta = set.f64s("mrac.theta_initial");
        let needed = mrac_structure.theta_len();
        if !theta.is_empty() && theta.len() != needed {
            return Err(invalid(
                "mrac.theta_initial",
                format!(
                    "has {} values; mrac.structure = {} needs {needed} (or none for zeros)",
                    theta.len(),
                    mrac_structure.name()
                ),
            ));
        }
        let mut theta_initial = [0.0; MRAC_THETA_CAPACITY];
        theta_initial[..theta.len()].copy_from_slice(theta);
        // θ(0) belongs to the selected structure; the other starts from zeros.
        let len_for = |s: MracStructure| if s == mrac_structure { theta.len() } else { 0 };
        let zeros = [0.0; MRAC_THETA_CAPACITY];
        let values_for = |s: MracStructure| if s == mrac_structure { theta_initial } else { zeros };

        let mrac_paper = MracPaperConfig {
            reference_model_a1: set.f64("mrac.reference_model.a1"),
            reference_model_a0: set.f64("mrac.reference_model.a0"),
            adaptation_enabled: set.bool("mrac.adaptation_enabled"),
            theta_initial: values_for(MracStructure::Paper),
            theta_initial_len: len_for(MracStructure::Paper),
            leakage: set.f64("mrac.leakage"),
            theta_norm_max: set.f64("mrac.theta_norm_max"),
            lambda: set.f64("mrac.paper.lambda"),
            b_lambda: set.f64("mrac.paper.b_lambda"),
            a: set.f64("mrac.paper.a"),
            adaptation_gain: set.f64("mrac.paper.adaptation_gain"),
        };
        let gains = set.f64s("mrac.rd3.adaptation_gains");
        if gains.len() != 6 || gains.iter().any(|g| !(*g > 0.0)) {
            return Err(invalid("mrac.rd3.adaptation_gains", "needs 6 values, each > 0"));
        }
        let mut adaptation_gains = [0.0; 6];
        adaptation_gains.copy_from_slice(gains);
        let mrac_rd3 = MracRd3Config {
            reference_model_a1: set.f64("mrac.reference_model.a1"),
            reference_model_a0: set.f64("mrac.reference_model.a0"),
            adaptation_enabled: set.bool("mrac.adaptation_enabled"),
            theta_initial: values_for(MracStructure::RelativeDegree3),
            theta_initial_len: len_for(MracStructure::RelativeDegree3),
            leakage: set.f64("mrac.leakage"),
            theta_norm_max: set.f64("mrac.theta_norm_max"),
            filter_pole: set.f64("mrac.rd3.filter_pole"),
            model_pole: set.f64("mrac.rd3.model_pole"),
            adaptation_gains,
            rho_gain: set.f64("mrac.rd3.rho_gain"),
            rho_initial: set.f64("mrac.rd3.rho_initial"),
            adaptation_law: AdaptationLaw::from_name(set.str("mrac.adaptation_law"))
                .ok_or_else(|| invalid("mrac.adaptation_law", "use gradient or least_squares"))?,
            friction_regressor: set.bool("mrac.friction_regressor"),
            least_squares: LeastSquaresConfig {
                forgetting_per_ms: set.f64("mrac.ls.forgetting_per_ms"),
                trace_max: set.f64("mrac.ls.trace_max"),
                dead_zone_v: set.f64("mrac.ls.dead_zone_v"),
                c0_min: set.f64("mrac.ls.c0_min"),
                c0_max: set.f64("mrac.ls.c0_max"),
            },
            guard_model_error_max_mm: set.f64("mrac.guard.model_error_max_m") * 1000.0,
            guard_fallback: GuardFallback::from_name(set.str("mrac.guard.fallback"))
                .ok_or_else(|| invalid("mrac.guard.fallback", "use warm_start or gradient"))?,
            nominal: None,
        };
        // θ(0) = 0 makes the incoming MRAC command nothing until it has adapted (a 60–80 mm transient
        // on the paper's sine after a switch from pole placement); the nominal model already gives
        // the matching point, so start there unless told otherwise.
        let mut mrac_rd3 = mrac_rd3;
        // θ* of the nominal model: least squares' scales and the divergence guard's fallback.
        mrac_rd3.nominal = Some(rd3_matching_parameters(model.gain, model.position_denominator(), &mrac_rd3)?);
        if mrac_rd3.theta_initial_len == 0 && set.bool("mrac.rd3.warm_start_from_model") {
            let matching = rd3_matching_parameters(model.gain, model.position_denominator(), &mrac_rd3)?;
            mrac_rd3.theta_initial[..matching.theta.len()].copy_from_slice(&matching.theta);
            mrac_rd3.theta_initial_len = matching.theta.len();
            mrac_rd3.rho_initial = matching.rho;
        }
        // Both structures are validated (and later built), whichever is selected: a switch of
        // mrac.structure must never find a configuration that cannot run.
        mrac_paper.validate()?;
        mrac_rd3.validate()?;

        let bumpless_transfer_time_s = set.f64("bumpless.transfer_time_s");
        if !(bumpless_transfer_time_s >= 0.0) {
            return Err(invalid("bumpless.transfer_time_s", "must be ≥ 0"));
        }
        let measurement_timeout_s = set.f64("measurement_timeout_s");
        if !(measurement_timeout_s > 0.0) {
            return Err(invalid("measurement_timeout_s", "must be > 0"));
        }
        let limits = Limits::new(
            set.f64("limits.max_velocity_m_s"),
            set.f64("limits.max_acceleration_m_s2"),
            set.f64("limits.max_jerk_m_s3"),
        )
        .map_err(|e| invalid("limits.max_velocity_m_s", e.to_string()))?;
        let drill = DrillConfig {
            approach_clearance_m: set.f64("drill.approach_clearance_m"),
            max_thrust_v: set.f64("drill.max_thrust_v"),
            max_following_error_m: set.f64("drill.max_following_error_m"),
            max_saturation_s: set.f64("drill.max_saturation_s"),
            in_position_m: set.f64("drill.in_position_m"),
            settle_timeout_s: set.f64("drill.settle_timeout_s"),
            preempt: set.bool("drill.preempt"),
            feedback_rate_hz: set.f64("drill.feedback_rate_hz"),
        };
        drill.validate().map_err(|(name, reason)| invalid(name, reason))?;
        let thrust_compensation = ThrustCompensationConfig {
            enabled: set.bool("drill.thrust_compensation"),
            lip_period_s: 60.0 / set.f64("drill.spindle_speed_rpm") / set.i64("drill.cutting_lips") as f64,
            feed_exponent: set.f64("drill.thrust_feed_exponent"),
            adaptation_rate: set.f64("drill.thrust_adaptation_rate"),
            max_v: drill.max_thrust_v,
        };
        initial_profile(set, &stroke, &limits)?;
        let sample_limits = sample_limits(set, &model, &stroke, period_s);
        Ok(ControllerConfig {
            limits,
            drill,
            thrust_compensation,
            controller,
            mrac_structure,
            rate_hz,
            period_s,
            model,
            pole_placement,
            mrac_paper,
            mrac_rd3,
            stroke,
            measurement_timeout_s,
            bumpless_transfer_time_s,
            friction_compensation,
            delay_compensation_s,
            planned_command: set.bool("planned_command"),
            sample_limits,
        })
    }

    /// A change of one parameter, validated as a whole: returns the new set and its configuration,
    /// or the reason it was refused (the caller's set is untouched). `at_runtime` refuses read-only
    /// parameters, as `ros2 param set` on a running node must.
    pub fn with_change(
        set: &ParamSet,
        name: &str,
        value: &Value,
        at_runtime: bool,
    ) -> Result<(ParamSet, ControllerConfig), ConfigError> {
        let mut next = set.clone();
        if at_runtime {
            next.set_at_runtime(name, value)?;
        } else {
            next.set(name, value)?;
        }
        let cfg = ControllerConfig::from_params(&next)?;
        Ok((next, cfg))
    }
}

/// The profile the `reference.*` parameters describe, checked against `stroke`: `None` when
/// `reference.waveform` is empty (hold the first measured position).
pub fn initial_profile(set: &ParamSet, stroke: &Stroke, limits: &Limits) -> Result<Option<ReferenceProfile>, ConfigError> {
    let profile = initial_profile_unchecked_rate(set, stroke, limits)?;
    if let Some(p) = &profile {
        crate::reference::check_followable(p, set.f64("rate_hz"))
            .map_err(|e| invalid("reference.frequency", format!("the reference.* profile is refused: {e}")))?;
    }
    Ok(profile)
}

fn initial_profile_unchecked_rate(set: &ParamSet, stroke: &Stroke, limits: &Limits) -> Result<Option<ReferenceProfile>, ConfigError> {
    let waveform = set.str("reference.waveform");
    if waveform.is_empty() {
        return Ok(None);
    }
    let profile = ReferenceProfile::from_fields(
        waveform,
        set.f64("reference.amplitude"),
        set.f64("reference.frequency"),
        set.f64("reference.offset"),
        set.f64("reference.phase"),
        set.f64("reference.duration"),
    )
    .and_then(|p| p.validate(stroke, limits).map(|()| p))
    .map_err(|e| invalid("reference.waveform", format!("the reference.* profile is refused: {e}")))?;
    Ok(Some(profile))
}

/// The `plausibility.*` rows as the gate's limits (0 for a motion bound: what the model reaches).
fn sample_limits(set: &ParamSet, model: &PlantModel, stroke: &Stroke, period_s: f64) -> SampleLimits {
    let (position_min_m, position_max_m) = SampleLimits::for_stroke(stroke, set.f64("plausibility.position_margin_m"));
    let (v_reach, a_reach) = reachable_motion(model);
    let or_model = |name: &str, reach: f64| match set.f64(name) {
        x if x > 0.0 => x,
        _ => reach,
    };
    SampleLimits {
        position_min_m,
        position_max_m,
        velocity_max_m_s: or_model("plausibility.velocity_max_m_s", v_reach),
        acceleration_max_m_s2: or_model("plausibility.acceleration_max_m_s2", a_reach),
        position_noise_m: set.f64("plausibility.position_noise_m"),
        stamp_lead_max_s: set.f64("plausibility.stamp_lead_max_s"),
        resync_samples: set.f64("plausibility.resync_samples").round() as u32,
        period_s,
    }
}
