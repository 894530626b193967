//! The feed_plant_sim parameter table and the validated plant configuration built from it.

use std::borrow::Cow;

use feed_model::{FeedModel, Metre};
use feed_params::spec::{double, double_start_only, integer, integer_start_only};
use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};

use crate::workpiece::Workpiece;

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
        double_start_only("rate_hz", 1000.0, Range::DoubleAbove { min: 0.0, max: 100000.0 }, "Hz", "plant step rate; one step holds the command for 1/rate_hz (ZOH)"),
        feed_model::params::GAIN,
        feed_model::params::A1,
        feed_model::params::A0,
        double("gain_scale", 1.0, Range::DoubleAbove { min: 0.0, max: 100.0 }, "", "multiplies the plant gain b0 (1 = as identified): a model-mismatch knob"),
        double("damping_scale", 1.0, Range::DoubleAbove { min: 0.0, max: 100.0 }, "", "multiplies a1 (1 = as identified): a model-mismatch knob"),
        double("friction.coulomb", 0.2, Range::Double { min: 0.0, max: 10.0 }, "V", "Coulomb friction of Eq. 3, input-referred (subtracted from the drive command against the motion)"),
        double("friction.stribeck", 0.1, Range::Double { min: 0.0, max: 10.0 }, "V", "extra static friction at rest (breakaway = coulomb + stribeck), decaying as exp(-(v/v_s)^2)"),
        double("friction.stribeck_velocity_m_s", 0.005, Range::DoubleAbove { min: 0.0, max: 10.0 }, "m/s", "Stribeck velocity v_s"),
        double("friction.viscous_v_per_m_s", 0.0, Range::Double { min: 0.0, max: 1e3 }, "V/(m/s)", "viscous friction beyond the identified damping, input-referred"),
        double("friction.stick_velocity_m_s", 1e-5, Range::DoubleAbove { min: 0.0, max: 1.0 }, "m/s", "Karnopp band: below this speed (or on a velocity reversal) the axis sticks unless the drive exceeds breakaway"),
        feed_model::params::COMMAND_LIMIT_V,
        double("quantization", 1e-6, Range::Double { min: 0.0, max: 0.01 }, "m", "position measurement step (encoder resolution); 0 = off"),
        double("noise_stddev_m", 0.0, Range::Double { min: 0.0, max: 0.01 }, "m", "standard deviation of seeded Gaussian position-measurement noise (added before quantisation); 0 = off"),
        integer_start_only("noise_seed", 1, 0, i64::MAX, "", "seed of the measurement-noise generator: the same seed gives the same noise bits"),
        double("stroke.min_m", -0.1, Range::Double { min: -10.0, max: 10.0 }, "m", "lower end stop (inelastic: position clamped, motion into the stop zeroed)"),
        double("stroke.max_m", 0.1, Range::Double { min: -10.0, max: 10.0 }, "m", "upper end stop (inelastic: position clamped, motion into the stop zeroed)"),
        double_start_only("initial_position_m", 0.0, Range::Double { min: -10.0, max: 10.0 }, "m", "position at start and after reset; strictly inside the stroke"),
        double("disturbance_v", 0.0, Range::Double { min: -100.0, max: 100.0 }, "V", "constant external disturbance (e.g. drilling thrust), input-referred: subtracted from the drive command; positive opposes positive motion"),
        double("workpiece.surface_m", 0.02, Range::Double { min: -10.0, max: 10.0 }, "m", "where the workpiece's near surface is along the axis (positive = into the work)"),
        double("workpiece.thickness_m", 0.0, Range::Double { min: 0.0, max: 10.0 }, "m", "workpiece thickness: a feed past surface + thickness breaks through; 0 = no workpiece (no thrust anywhere)"),
        double("drilling.thrust_v", 1.5, Range::Double { min: 0.0, max: 100.0 }, "V", "input-referred thrust at drilling.nominal_feed_m_s with the point fully engaged"),
        double("drilling.nominal_feed_m_s", 0.002, Range::DoubleAbove { min: 0.0, max: 10.0 }, "m/s", "feed rate at which the thrust is drilling.thrust_v"),
        double("drilling.feed_exponent", 0.8, Range::Double { min: 0.0, max: 3.0 }, "", "n of thrust ∝ feed^n (Shaw and Oxford's drilling thrust relation: 0.8)"),
        double("drilling.point_length_m", 0.0015, Range::DoubleAbove { min: 0.0, max: 0.1 }, "m", "axial length of the drill point: the thrust rises over it on entry and falls over it at breakthrough (a 118° point on a 5 mm drill: 1.5 mm)"),
        double("drilling.variation", 0.0, Range::Double { min: 0.0, max: 1.0 }, "", "hard spots: relative thrust variation along the depth, seeded, piecewise linear (0 = uniform material)"),
        double("drilling.variation_length_m", 0.001, Range::DoubleAbove { min: 0.0, max: 1.0 }, "m", "hard spots: spacing of the variation's knots along the depth"),
        double("drilling.spindle_speed_rpm", 600.0, Range::DoubleAbove { min: 0.0, max: 1e6 }, "rpm", "spindle speed: each cutting lip cuts the chip the previous one left one lip pitch earlier (600 rpm, 2 lips and 2 mm/s: 0.1 mm per lip, 0.2 mm/rev, a titanium feed)"),
        integer("drilling.cutting_lips", 2, 1, 16, "", "cutting lips of the drill (2: a twist drill): the chip thickness is the tip's depth beyond the bottom the previous lip left, one revolution / lips earlier"),
        // 32 bits are plenty of materials, and keep range + 1 representable for clients.
        integer("drilling.variation_seed", 1, 0, u32::MAX as i64, "", "hard spots: seed of the variation (the same seed gives the same material)"),
        double("command_delay_s", 0.0, Range::Double { min: 0.0, max: 1.0 }, "s", "each command takes effect this long after its sample (the previous one holds until then), as a real drive applies it after transport and compute delay; below one period; 0 = at the sample. feed_sim and lockstep; the realtime node applies each command from its measured arrival instead"),
        integer("substeps", 10, 1, 1000, "", "internal sub-steps per period for the friction and end-stop nonlinearities (the linear part is exact at any count)"),
        double("command_timeout_s", 0.05, Range::Double { min: 0.0, max: 60.0 }, "s", "the node applies 0 V when no command arrived for this long; 0 = never time out"),
        double_start_only("duration_s", 0.0, Range::Double { min: 0.0, max: 1e9 }, "s", "the node stops cleanly after this much plant time (either mode); 0 = run until stopped"),
        double("lockstep_resend_s", 0.5, Range::DoubleAbove { min: 0.0, max: 60.0 }, "s", "lockstep: re-publish the current sample when its command has not come within this long"),
        double_start_only("spin_s", 0.0, Range::Double { min: 0.0, max: 0.01 }, "s", "realtime: busy-wait this long before each deadline instead of sleeping (less wake-up jitter, costs CPU); 0 = sleep only"),
        ParamSpec {
            name: "stats_file",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "at exit, write the run statistics (cycles, missed cycles, jitter, latency, ...) as JSON to this file; empty = none",
            runtime: false,
        },
        ParamSpec {
            name: "delay_trace_file",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "realtime: at exit, write which command each period applied and from when (its delay after the sample), and the true position at its end, as JSON to this file, for feed_sim --delay-trace; empty = none",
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

/// The plant's configuration in SI units. Build it with [`PlantConfig::from_params`]; a hand-built one is checked again by
/// [`PlantConfig::validate`] in `Plant::new` and `Plant::reconfigure`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    pub mode: PlantMode,
    pub rate_hz: f64,
    /// The identified plant (Eq. 4/5) and the drive's command limit, before the mismatch knobs.
    pub model: FeedModel<Metre>,
    pub gain_scale: f64,
    pub damping_scale: f64,
    pub friction_coulomb_v: f64,
    pub friction_stribeck_v: f64,
    pub friction_stribeck_velocity_m_s: f64,
    pub friction_viscous_v_per_m_s: f64,
    pub friction_stick_velocity_m_s: f64,
    pub quantization_m: f64,
    pub noise_stddev_m: f64,
    pub noise_seed: u64,
    pub stroke_min_m: f64,
    pub stroke_max_m: f64,
    pub initial_position_m: f64,
    pub disturbance_v: f64,
    pub substeps: u32,
    pub command_timeout_s: f64,
    /// Each command acts this long after its sample [s], 0 ≤ δ < period.
    pub command_delay_s: f64,
    /// The workpiece and its drilling thrust (absent when its thickness is 0).
    pub workpiece: Workpiece,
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
            model: FeedModel::from_params(p).map_err(|e| ConfigError::Invalid { name: e.name, reason: e.reason })?,
            gain_scale: p.f64("gain_scale"),
            damping_scale: p.f64("damping_scale"),
            friction_coulomb_v: p.f64("friction.coulomb"),
            friction_stribeck_v: p.f64("friction.stribeck"),
            friction_stribeck_velocity_m_s: p.f64("friction.stribeck_velocity_m_s"),
            friction_viscous_v_per_m_s: p.f64("friction.viscous_v_per_m_s"),
            friction_stick_velocity_m_s: p.f64("friction.stick_velocity_m_s"),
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
            command_delay_s: p.f64("command_delay_s"),
            workpiece: Workpiece {
                surface_m: p.f64("workpiece.surface_m"),
                thickness_m: p.f64("workpiece.thickness_m"),
                thrust_v: p.f64("drilling.thrust_v"),
                nominal_feed_m_s: p.f64("drilling.nominal_feed_m_s"),
                feed_exponent: p.f64("drilling.feed_exponent"),
                point_length_m: p.f64("drilling.point_length_m"),
                variation: p.f64("drilling.variation"),
                variation_length_m: p.f64("drilling.variation_length_m"),
                variation_seed: integer_param(p, "drilling.variation_seed")?,
                revolution_s: 60.0 / p.f64("drilling.spindle_speed_rpm"),
                cutting_lips: u32::try_from(integer_param(p, "drilling.cutting_lips")?).map_err(|_| ConfigError::Invalid {
                    name: "drilling.cutting_lips",
                    reason: format!("drilling.cutting_lips = {} does not fit a 32-bit count", p.i64("drilling.cutting_lips")),
                })?,
            },
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every field against its row of [`PARAMS`] (same reasons as a rejected `ros2 param set`)
    /// and the rules between parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.model.validate().map_err(|e| ConfigError::Invalid { name: e.name, reason: e.reason })?;
        let w = &self.workpiece;
        let doubles: [(&'static str, f64); 27] = [
            ("drilling.spindle_speed_rpm", 60.0 / w.revolution_s),
            ("workpiece.surface_m", w.surface_m),
            ("workpiece.thickness_m", w.thickness_m),
            ("drilling.thrust_v", w.thrust_v),
            ("drilling.nominal_feed_m_s", w.nominal_feed_m_s),
            ("drilling.feed_exponent", w.feed_exponent),
            ("drilling.point_length_m", w.point_length_m),
            ("drilling.variation", w.variation),
            ("drilling.variation_length_m", w.variation_length_m),
            ("rate_hz", self.rate_hz),
            ("gain_scale", self.gain_scale),
            ("damping_scale", self.damping_scale),
            ("friction.coulomb", self.friction_coulomb_v),
            ("friction.stribeck", self.friction_stribeck_v),
            ("friction.stribeck_velocity_m_s", self.friction_stribeck_velocity_m_s),
            ("friction.viscous_v_per_m_s", self.friction_viscous_v_per_m_s),
            ("friction.stick_velocity_m_s", self.friction_stick_velocity_m_s),
            ("quantization", self.quantization_m),
            ("noise_stddev_m", self.noise_stddev_m),
            ("stroke.min_m", self.stroke_min_m),
            ("stroke.max_m", self.stroke_max_m),
            ("initial_position_m", self.initial_position_m),
            ("disturbance_v", self.disturbance_v),
            ("command_timeout_s", self.command_timeout_s),
            ("command_delay_s", self.command_delay_s),
            ("substeps", self.substeps as f64),
            ("drilling.cutting_lips", w.cutting_lips as f64),
        ];
        for (name, value) in doubles {
            let spec = spec(name);
            let candidate = match spec.default {
                Value::Integer(_) => Value::Integer(value as i64),
                _ => Value::Double(value),
            };
            spec.check(&candidate).map_err(|reason| ConfigError::Invalid { name, reason })?;
        }
        if self.workpiece.variation_seed > u32::MAX as u64 {
            return Err(ConfigError::Invalid {
                name: "drilling.variation_seed",
                reason: format!("drilling.variation_seed = {} is out of range: allowed [0, {}]", self.workpiece.variation_seed, u32::MAX),
            });
        }
        if self.noise_seed > i64::MAX as u64 {
            return Err(ConfigError::Invalid {
                name: "noise_seed",
                reason: format!("noise_seed = {} is out of range: allowed [0, {}]", self.noise_seed, i64::MAX),
            });
        }
        if !(self.command_delay_s < self.period_s()) {
            return Err(ConfigError::Invalid {
                name: "command_delay_s",
                reason: format!(
                    "command_delay_s = {} s must be below one period ({} s at rate_hz = {})",
                    self.command_delay_s,
                    self.period_s(),
                    self.rate_hz
                ),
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

    /// The speed-loop numerator b0 · gain_scale [m/(V·s³)].
    pub fn effective_b0_m_per_s3_v(&self) -> f64 {
        self.model.gain * self.gain_scale
    }

    /// a1 · damping_scale [1/s].
    pub fn effective_a1_per_s(&self) -> f64 {
        self.model.a1 * self.damping_scale
    }

    /// Whether Coulomb or Stribeck friction is on. Otherwise the plant is linear (viscous friction is
    /// linear) and steps each period exactly, without sub-steps.
    pub fn has_nonlinear_friction(&self) -> bool {
        self.friction_coulomb_v > 0.0 || self.friction_stribeck_v > 0.0
    }
}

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
