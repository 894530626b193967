//! The feed_plant_sim parameter table and the validated plant configuration built from it.

use std::borrow::Cow;

use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};

/// How the node advances time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantMode {
    /// The node steps on its own monotonic clock at `rate_hz`.
    Realtime,
    /// The node advances one period per received command and publishes /clock.
    Lockstep,
}

impl PlantMode {
    pub fn as_str(self) -> &'static str {
        match self {
            PlantMode::Realtime => "realtime",
            PlantMode::Lockstep => "lockstep",
        }
    }
    fn parse(s: &str) -> Option<PlantMode> {
        match s {
            "realtime" => Some(PlantMode::Realtime),
            "lockstep" => Some(PlantMode::Lockstep),
            _ => None,
        }
    }
}

/// The paper's identified speed loop, Eq. 5: Gv(s) = b0 / (s² + a1 s + a0), in mm/s per volt.
pub const PAPER_B0_MM_PER_S3_V: f64 = 7021589.65;
pub const PAPER_A1_PER_S: f64 = 67.3;
pub const PAPER_A0_PER_S2: f64 = 35284.37;

const fn double(
    name: &'static str,
    default: f64,
    range: Range,
    unit: &'static str,
    description: &'static str,
    runtime: bool,
) -> ParamSpec {
    ParamSpec { name, default: Value::Double(default), range, unit, description, runtime }
}

/// mode=realtime: the part of a period the plant waits for the answer to its sample before it
/// steps with the previous command instead (a missed cycle). Outside the node feature, so the
/// real-time benchmark's machine floor counts misses by the same bound.
pub const ANSWER_WAIT_FRACTION: f64 = 0.9;

/// Every feed_plant_sim parameter. Names fixed by INTERFACE.md: mode, rate_hz, friction.coulomb,
/// friction.stribeck, gain_scale, quantization.
pub static PARAMS: ParamTable = ParamTable {
    node: "feed_plant_sim",
    params: &[
        ParamSpec {
            name: "mode",
            default: Value::String(Cow::Borrowed("realtime")),
            range: Range::OneOf(&["realtime", "lockstep"]),
            unit: "",
            description: "realtime: step on the node's own monotonic clock at rate_hz; lockstep: one step per received command, publishing /clock",
            runtime: false,
        },
        double("rate_hz", 1000.0, Range::DoubleAbove { min: 0.0, max: 100000.0 }, "Hz", "plant step rate; one step holds the command for 1/rate_hz (ZOH)", false),
        double("model.gain", PAPER_B0_MM_PER_S3_V, Range::DoubleAbove { min: 0.0, max: 1e12 }, "mm/s^3/V", "b0 of Eq. 5, Gv(s) = b0/(s^2 + a1 s + a0), in the paper's mm (converted to m inside)", true),
        double("model.a1", PAPER_A1_PER_S, Range::DoubleAbove { min: 0.0, max: 1e6 }, "1/s", "a1 of Eq. 5 (damping term); must be > 0 for a stable speed loop", true),
        double("model.a0", PAPER_A0_PER_S2, Range::DoubleAbove { min: 0.0, max: 1e10 }, "1/s^2", "a0 of Eq. 5 (stiffness term); must be > 0 for a stable speed loop", true),
        double("gain_scale", 1.0, Range::DoubleAbove { min: 0.0, max: 100.0 }, "", "multiplies the plant gain b0 (1 = as identified): a model-mismatch knob", true),
        double("damping_scale", 1.0, Range::DoubleAbove { min: 0.0, max: 100.0 }, "", "multiplies a1 (1 = as identified): a model-mismatch knob", true),
        double("friction.coulomb", 0.2, Range::Double { min: 0.0, max: 10.0 }, "V", "Coulomb friction of Eq. 3, input-referred (subtracted from the drive command against the motion)", true),
        double("friction.stribeck", 0.1, Range::Double { min: 0.0, max: 10.0 }, "V", "extra static friction at rest (breakaway = coulomb + stribeck), decaying as exp(-(v/v_s)^2)", true),
        double("friction.stribeck_velocity_m_s", 0.005, Range::DoubleAbove { min: 0.0, max: 10.0 }, "m/s", "Stribeck velocity v_s", true),
        double("friction.viscous_v_per_m_s", 0.0, Range::Double { min: 0.0, max: 1e3 }, "V/(m/s)", "viscous friction beyond the identified damping, input-referred", true),
        double("friction.stick_velocity_m_s", 1e-5, Range::DoubleAbove { min: 0.0, max: 1.0 }, "m/s", "Karnopp band: below this speed (or on a velocity reversal) the axis sticks unless the drive exceeds breakaway", true),
        double("saturation_v", 10.0, Range::DoubleAbove { min: 0.0, max: 1000.0 }, "V", "drive command saturation: the applied voltage is clamped to +-saturation_v", true),
        double("quantization", 1e-6, Range::Double { min: 0.0, max: 0.01 }, "m", "position measurement step (encoder resolution); 0 = off", true),
        double("noise_stddev_m", 0.0, Range::Double { min: 0.0, max: 0.01 }, "m", "standard deviation of seeded Gaussian position-measurement noise (added before quantisation); 0 = off", true),
        ParamSpec {
            name: "noise_seed",
            default: Value::Integer(1),
            range: Range::Integer { min: 0, max: i64::MAX },
            unit: "",
            description: "seed of the measurement-noise generator: the same seed gives the same noise bits",
            runtime: false,
        },
        double("stroke.min_m", -0.1, Range::Double { min: -10.0, max: 10.0 }, "m", "lower end stop (inelastic: position clamped, motion into the stop zeroed)", true),
        double("stroke.max_m", 0.1, Range::Double { min: -10.0, max: 10.0 }, "m", "upper end stop (inelastic: position clamped, motion into the stop zeroed)", true),
        double("initial_position_m", 0.0, Range::Double { min: -10.0, max: 10.0 }, "m", "position at start and after reset; strictly inside the stroke", false),
        double("disturbance_v", 0.0, Range::Double { min: -100.0, max: 100.0 }, "V", "constant external disturbance (e.g. drilling thrust), input-referred: subtracted from the drive command; positive opposes positive motion", true),
        ParamSpec {
            name: "substeps",
            default: Value::Integer(10),
            range: Range::Integer { min: 1, max: 1000 },
            unit: "",
            description: "internal sub-steps per period for the friction and end-stop nonlinearities (the linear part is exact at any count)",
            runtime: true,
        },
        double("command_timeout_s", 0.05, Range::Double { min: 0.0, max: 60.0 }, "s", "the node applies 0 V when no command arrived for this long; 0 = never time out", true),
        double("duration_s", 0.0, Range::Double { min: 0.0, max: 1e9 }, "s", "the node stops cleanly after this much plant time (either mode); 0 = run until stopped", false),
        double("lockstep_resend_s", 0.5, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s", "lockstep: re-publish the current sample when its command has not come within this long", true),
        double("spin_s", 0.0, Range::Double { min: 0.0, max: 0.01 }, "s", "realtime: busy-wait this long before each deadline instead of sleeping (less wake-up jitter, costs CPU); 0 = sleep only", false),
        ParamSpec {
            name: "stats_file",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "at exit, write the run statistics (cycles, missed cycles, jitter, latency, ...) as JSON to this file; empty = none",
            runtime: false,
        },
        feed_params::scheduling::CPU_AFFINITY,
        feed_params::scheduling::THREAD_PRIORITY,
    ],
};

/// A parameter set that cannot make a plant, with the reason a user sees.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{reason}")]
    Invalid { name: &'static str, reason: String },
}

impl ConfigError {
    /// The parameter the error is about (for a cross-parameter rule, the one named first).
    pub fn name(&self) -> &'static str {
        match self {
            ConfigError::Invalid { name, .. } => name,
        }
    }
}

/// The plant's configuration in SI units (the model coefficients in the paper's units, as the table
/// says). Build it with [`PlantConfig::from_params`]; a hand-built one is checked again by
/// [`PlantConfig::validate`] in `Plant::new` and `Plant::reconfigure`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    pub mode: PlantMode,
    pub rate_hz: f64,
    /// b0 of Eq. 5 in the paper's units (mm/s³ per V).
    pub model_gain_mm_per_s3_v: f64,
    pub model_a1_per_s: f64,
    pub model_a0_per_s2: f64,
    pub gain_scale: f64,
    pub damping_scale: f64,
    pub friction_coulomb_v: f64,
    pub friction_stribeck_v: f64,
    pub friction_stribeck_velocity_m_s: f64,
    pub friction_viscous_v_per_m_s: f64,
    pub friction_stick_velocity_m_s: f64,
    pub saturation_v: f64,
    pub quantization_m: f64,
    pub noise_stddev_m: f64,
    pub noise_seed: u64,
    pub stroke_min_m: f64,
    pub stroke_max_m: f64,
    pub initial_position_m: f64,
    pub disturbance_v: f64,
    pub substeps: u32,
    pub command_timeout_s: f64,
}

impl Default for PlantConfig {
    /// The table's defaults (the paper's plant with the plausible friction set).
    fn default() -> Self {
        match PlantConfig::from_params(&ParamSet::defaults(&PARAMS)) {
            Ok(c) => c,
            Err(e) => panic!("the feed_plant_sim table's defaults are invalid: {e}"),
        }
    }
}

impl PlantConfig {
    /// Reads and validates a whole parameter set (per-parameter ranges and the rules between them).
    pub fn from_params(p: &ParamSet) -> Result<PlantConfig, ConfigError> {
        let mode = PlantMode::parse(p.str("mode")).ok_or_else(|| ConfigError::Invalid {
            name: "mode",
            reason: format!("mode = '{}' is not allowed: use one of realtime, lockstep", p.str("mode")),
        })?;
        let config = PlantConfig {
            mode,
            rate_hz: p.f64("rate_hz"),
            model_gain_mm_per_s3_v: p.f64("model.gain"),
            model_a1_per_s: p.f64("model.a1"),
            model_a0_per_s2: p.f64("model.a0"),
            gain_scale: p.f64("gain_scale"),
            damping_scale: p.f64("damping_scale"),
            friction_coulomb_v: p.f64("friction.coulomb"),
            friction_stribeck_v: p.f64("friction.stribeck"),
            friction_stribeck_velocity_m_s: p.f64("friction.stribeck_velocity_m_s"),
            friction_viscous_v_per_m_s: p.f64("friction.viscous_v_per_m_s"),
            friction_stick_velocity_m_s: p.f64("friction.stick_velocity_m_s"),
            saturation_v: p.f64("saturation_v"),
            quantization_m: p.f64("quantization"),
            noise_stddev_m: p.f64("noise_stddev_m"),
            noise_seed: integer_param(p, "noise_seed")?,
            stroke_min_m: p.f64("stroke.min_m"),
            stroke_max_m: p.f64("stroke.max_m"),
            initial_position_m: p.f64("initial_position_m"),
            disturbance_v: p.f64("disturbance_v"),
            substeps: u32::try_from(integer_param(p, "substeps")?).map_err(|_| ConfigError::Invalid {
                name: "substeps",
                reason: format!("substeps = {} does not fit a 32-bit count", p.i64("substeps")),
            })?,
            command_timeout_s: p.f64("command_timeout_s"),
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every field against its row of [`PARAMS`] (same reasons as a rejected `ros2 param set`)
    /// and the rules between parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let doubles: [(&'static str, f64); 20] = [
            ("rate_hz", self.rate_hz),
            ("model.gain", self.model_gain_mm_per_s3_v),
            ("model.a1", self.model_a1_per_s),
            ("model.a0", self.model_a0_per_s2),
            ("gain_scale", self.gain_scale),
            ("damping_scale", self.damping_scale),
            ("friction.coulomb", self.friction_coulomb_v),
            ("friction.stribeck", self.friction_stribeck_v),
            ("friction.stribeck_velocity_m_s", self.friction_stribeck_velocity_m_s),
            ("friction.viscous_v_per_m_s", self.friction_viscous_v_per_m_s),
            ("friction.stick_velocity_m_s", self.friction_stick_velocity_m_s),
            ("saturation_v", self.saturation_v),
            ("quantization", self.quantization_m),
            ("noise_stddev_m", self.noise_stddev_m),
            ("stroke.min_m", self.stroke_min_m),
            ("stroke.max_m", self.stroke_max_m),
            ("initial_position_m", self.initial_position_m),
            ("disturbance_v", self.disturbance_v),
            ("command_timeout_s", self.command_timeout_s),
            ("substeps", self.substeps as f64),
        ];
        for (name, value) in doubles {
            let spec = spec(name);
            let candidate = match spec.default {
                Value::Integer(_) => Value::Integer(value as i64),
                _ => Value::Double(value),
            };
            spec.check(&candidate).map_err(|reason| ConfigError::Invalid { name, reason })?;
        }
        if self.noise_seed > i64::MAX as u64 {
            return Err(ConfigError::Invalid {
                name: "noise_seed",
                reason: format!("noise_seed = {} is out of range: allowed [0, {}]", self.noise_seed, i64::MAX),
            });
        }
        if self.stroke_min_m >= self.stroke_max_m {
            return Err(ConfigError::Invalid {
                name: "stroke.min_m",
                reason: format!(
                    "stroke.min_m ({} m) must be below stroke.max_m ({} m)",
                    self.stroke_min_m, self.stroke_max_m
                ),
            });
        }
        if !(self.stroke_min_m < self.initial_position_m && self.initial_position_m < self.stroke_max_m) {
            return Err(ConfigError::Invalid {
                name: "initial_position_m",
                reason: format!(
                    "initial_position_m ({} m) must lie strictly inside the stroke ({} m, {} m)",
                    self.initial_position_m, self.stroke_min_m, self.stroke_max_m
                ),
            });
        }
        Ok(())
    }

    /// One plant step: the command is held for this long.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The speed-loop numerator in SI: b0 · gain_scale, converted from mm to m.
    pub fn effective_b0_m_per_s3_v(&self) -> f64 {
        self.model_gain_mm_per_s3_v * self.gain_scale * MM_TO_M
    }

    /// a1 · damping_scale.
    pub fn effective_a1_per_s(&self) -> f64 {
        self.model_a1_per_s * self.damping_scale
    }

    /// Whether Coulomb or Stribeck friction is on. Otherwise the plant is linear (viscous friction is
    /// linear) and steps each period exactly, without sub-steps.
    pub fn has_nonlinear_friction(&self) -> bool {
        self.friction_coulomb_v > 0.0 || self.friction_stribeck_v > 0.0
    }
}

const MM_TO_M: f64 = 1e-3;

fn spec(name: &str) -> &'static ParamSpec {
    match PARAMS.spec(name) {
        Some(s) => s,
        None => panic!("feed_plant_sim validates '{name}', which is not in its table"),
    }
}

fn integer_param(p: &ParamSet, name: &'static str) -> Result<u64, ConfigError> {
    let value = p.i64(name);
    u64::try_from(value).map_err(|_| ConfigError::Invalid {
        name,
        reason: format!("{name} = {value} must not be negative"),
    })
}
