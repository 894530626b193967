//! The `feed_controller` parameter table and the validated configuration built from it.
//!
//! [`ControllerConfig::from_params`] checks the whole set (each value's range is checked by
//! `feed_params`; the rules between parameters here) and does all the design (Ackermann, the
//! observer, the discretisations, the MRAC filters), so a node swaps in a new configuration between
//! two cycles at no cost to the loop. A rejected set changes nothing.

use std::borrow::Cow;

use feed_params::{ParamError, ParamSet, ParamSpec, ParamTable, Range, Value};

use crate::design::{DesignError, PlantModel};
use crate::law::mrac::{rd3_matching_parameters, MracConfigError, MracPaperConfig, MracRd3Config, DEFAULT_THETA_NORM_MAX, MRAC_THETA_CAPACITY};
use crate::law::pole_placement::{PolePlacementDesign, Poles};
use crate::reference::{ReferenceError, ReferenceProfile, Stroke};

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

const fn double(name: &'static str, default: f64, range: Range, unit: &'static str, description: &'static str) -> ParamSpec {
    ParamSpec { name, default: Value::Double(default), range, unit, description, runtime: true }
}

const fn array(name: &'static str, default: &'static [f64], range: Range, unit: &'static str, description: &'static str) -> ParamSpec {
    ParamSpec { name, default: Value::DoubleArray(Cow::Borrowed(default)), range, unit, description, runtime: true }
}

const fn flag(name: &'static str, default: bool, description: &'static str) -> ParamSpec {
    ParamSpec { name, default: Value::Bool(default), range: Range::Any, unit: "", description, runtime: true }
}

const fn choice(name: &'static str, default: &'static str, options: &'static [&'static str], description: &'static str) -> ParamSpec {
    ParamSpec { name, default: Value::String(Cow::Borrowed(default)), range: Range::OneOf(options), unit: "", description, runtime: true }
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
            "Control law driving the axis: pole placement with reduced-order observer (Section 2) or MRAC (Section 3). Switchable while running, bumplessly."),
        double("rate_hz", 1000.0, Range::DoubleAbove { min: 0.0, max: 20000.0 }, "Hz",
            "Control loop rate; the observer and MRAC filters are discretised for it (changing it re-designs them)."),
        double("command_limit_v", 10.0, Range::DoubleAbove { min: 0.0, max: 100.0 }, "V",
            "Drive command saturation: the command is clamped to ±this value."),
        double("model.gain", 7021589.65, POSITIVE, "mm/(V·s³)",
            "Nominal speed loop Gv(s) = gain/(s² + a1·s + a0), mm/s per V (paper units, Eq. 4): numerator."),
        double("model.a1", 67.3, Range::Double { min: -1e6, max: 1e6 }, "1/s",
            "Nominal speed loop: coefficient of s in the denominator (damping)."),
        double("model.a0", 35284.37, Range::Double { min: -1e9, max: 1e9 }, "1/s²",
            "Nominal speed loop: constant term of the denominator (stiffness)."),
        array("pole_placement.poles_real", &[-150.0, -150.0, -750.0], POLE_RE, "rad/s",
            "Real parts of the three closed-loop poles (all < 0); the paper's −150 ± 157.35j, −750 give ≤ 5 % overshoot."),
        array("pole_placement.poles_imag", &[157.35, -157.35, 0.0], POLE_IM, "rad/s",
            "Imaginary parts of the closed-loop poles, paired with poles_real; complex poles in conjugate pairs."),
        array("observer.poles_real", &[-200.0, -200.0], OBS_RE, "rad/s",
            "Real parts of the two reduced-order observer poles (all < 0); the paper's (λ+200)²."),
        array("observer.poles_imag", &[0.0, 0.0], OBS_IM, "rad/s",
            "Imaginary parts of the observer poles (0 or a conjugate pair)."),
        flag("pole_placement.feedforward", false,
            "Add reference velocity/acceleration feed-forward (K·x_ref plus the speed loop's inverse). Off reproduces the paper (4.83 mm on its 2 Hz sine)."),
        double("stroke.min_m", -0.1, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Lower end of the allowed travel; profiles and setpoints leaving [min, max] are refused."),
        double("stroke.max_m", 0.1, Range::Double { min: -10.0, max: 10.0 }, "m",
            "Upper end of the allowed travel (must exceed stroke.min_m)."),
        double("measurement_timeout_s", 0.1, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s",
            "A measurement older than this commands 0 V and raises the fault flag."),
        double("bumpless.transfer_time_s", 0.05, Range::Double { min: 0.0, max: 10.0 }, "s",
            "Time constant of the decaying offset that removes the command difference at a controller switch or re-tune (0 = none)."),
        choice("mrac.structure", "relative_degree_3", &["paper", "relative_degree_3"],
            "MRAC structure: the paper's scheme as written (relative degree 2) or a direct MRAC for the plant's true relative degree 3."),
        flag("mrac.adaptation_enabled", true, "Adapt θ (false freezes it where it is)."),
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
    pub command_limit_v: f64,
    pub model: PlantModel,
    pub pole_placement: PolePlacementDesign,
    pub mrac_paper: MracPaperConfig,
    pub mrac_rd3: MracRd3Config,
    pub stroke: Stroke,
    pub measurement_timeout_s: f64,
    pub bumpless_transfer_time_s: f64,
}

impl From<ParamError> for ConfigError {
    fn from(e: ParamError) -> ConfigError {
        ConfigError::Param(e.to_string())
    }
}

fn invalid(name: &'static str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { name, reason: reason.into() }
}

fn poles<const N: usize>(set: &ParamSet, re_name: &'static str, im_name: &'static str) -> Result<Poles<N>, ConfigError> {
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
    let mut out = Poles { re: [0.0; N], im: [0.0; N] };
    out.re.copy_from_slice(re);
    out.im.copy_from_slice(im);
    Ok(out)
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
        let command_limit_v = set.f64("command_limit_v");
        if !(command_limit_v > 0.0) {
            return Err(invalid("command_limit_v", "must be > 0"));
        }
        let model = PlantModel::new(set.f64("model.gain"), set.f64("model.a1"), set.f64("model.a0"))?;
        let pole_placement = PolePlacementDesign::new(
            model,
            poles::<3>(set, "pole_placement.poles_real", "pole_placement.poles_imag")?,
            poles::<2>(set, "observer.poles_real", "observer.poles_imag")?,
            period_s,
            set.bool("pole_placement.feedforward"),
        )?;
        // The discrete observer must be stable at this rate (ZOH keeps stable poles stable, but a
        // pole far beyond the sampling rate gives an observer that is ill-conditioned numerically).
        let fastest = pole_placement.observer_poles.re.iter().chain(&pole_placement.poles.re).fold(0.0f64, |m, p| m.max(-p));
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
        };
        // θ(0) = 0 makes the incoming MRAC command nothing until it has adapted (a 60–80 mm transient
        // on the paper's sine after a switch from pole placement); the nominal model already gives
        // the matching point, so start there unless told otherwise.
        let mut mrac_rd3 = mrac_rd3;
        if mrac_rd3.theta_initial_len == 0 && set.bool("mrac.rd3.warm_start_from_model") {
            let matching = rd3_matching_parameters(model.gain, [0.0, model.a0, model.a1], &mrac_rd3)?;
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
        initial_profile(set, &stroke)?;
        Ok(ControllerConfig {
            controller,
            mrac_structure,
            rate_hz,
            period_s,
            command_limit_v,
            model,
            pole_placement,
            mrac_paper,
            mrac_rd3,
            stroke,
            measurement_timeout_s,
            bumpless_transfer_time_s,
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
pub fn initial_profile(set: &ParamSet, stroke: &Stroke) -> Result<Option<ReferenceProfile>, ConfigError> {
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
    .and_then(|p| p.validate(stroke).map(|()| p))
    .map_err(|e| invalid("reference.waveform", format!("the reference.* profile is refused: {e}")))?;
    Ok(Some(profile))
}
