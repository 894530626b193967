//! The feed axis plant of the paper, as a simulator: the identified speed loop of Eq. 5,
//! Gv(s) = b0/(s² + a1 s + a0) volts → velocity, integrated to position, with Eq. 3's friction
//! (Coulomb + Stribeck, Karnopp stick), an external disturbance, command saturation, stroke end stops,
//! a workpiece whose drilling thrust loads the axis while it feeds into it ([`workpiece`]),
//! and a position sensor with quantisation and seeded Gaussian noise.
//!
//! SI throughout: metres, volts, seconds; the model is [`feed_model`]'s, in metres.
//!
//! The state is [x, v, a] (position, velocity, acceleration):
//! ẋ = v, v̇ = a, ȧ = −a0 v − a1 a + b0 u, with u the net input-referred voltage
//! u = sat(command) − disturbance − friction. The linear part is discretised exactly (ZOH, matrix
//! exponential); the nonlinear part is held constant over `substeps` sub-steps per period.
//! With `command_delay_s = δ` each command acts from `δ` after its sample, the previous one
//! holding until then (both segments are exact for the linear part and sub-stepped with friction).
//!
//! ```
//! use feed_plant_sim::{Plant, PlantConfig};
//! let mut plant = Plant::new(&PlantConfig::default()).unwrap();
//! for _ in 0..100 {
//!     plant.step(1.0); // 1 V for 0.1 s: above the 0.3 V breakaway, so the axis moves
//! }
//! assert!(plant.state().position_m > 0.0);
//! ```

pub mod command_timing;
mod config;
pub mod discretize;
pub mod friction;
pub mod noise;
pub mod workpiece;
/// The feed_plant_sim ROS 2 node (feature `node`, on by default).
#[cfg(feature = "node")]
pub mod node;

pub use config::{ConfigError, PlantConfig, PlantMode, ANSWER_WAIT_FRACTION, PARAMS};

use discretize::{zoh_discretize, LtiError};
use friction::{Friction, FrictionPhase};
use nalgebra::{SMatrix, SVector};
use noise::GaussianNoise;
use workpiece::Chip;

type Matrix3 = SMatrix<f64, 3, 3>;
type Vector3 = SVector<f64, 3>;

/// Indices into the state vector [x, v, a].
const POSITION: usize = 0;
const VELOCITY: usize = 1;
const ACCELERATION: usize = 2;

/// A snapshot of the plant after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Simulated time since start or reset.
    pub time_s: f64,
    /// True position (not what the sensor reports: see [`Plant::measured_position_m`]).
    pub position_m: f64,
    pub velocity_m_s: f64,
    pub acceleration_m_s2: f64,
    /// The command after saturation, as held over the last period.
    pub applied_voltage_v: f64,
    /// Input-referred friction over the last period (mean over its sub-steps), including viscous.
    pub friction_v: f64,
    /// Total input-referred disturbance (parameter + external input) over the last period.
    pub disturbance_v: f64,
    /// The workpiece's drilling thrust over the last period (mean over its sub-steps) [V].
    pub thrust_v: f64,
    /// Held by static friction at the end of the last period.
    pub stuck: bool,
    /// Resting against an end stop at the end of the last period.
    pub at_end_stop: bool,
}

/// Run-time input errors. The plant is left unchanged.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlantError {
    #[error("the disturbance must be a finite voltage, got {value_v}")]
    NonFiniteDisturbance { value_v: f64 },
}

/// The ZOH-discretised linear part for one hold length.
#[derive(Clone, Copy, Debug)]
struct DiscreteModel {
    /// The hold length it was made for [s].
    length_s: f64,
    ad: Matrix3,
    /// Response to 1 V held (b0 already applied).
    bd: Vector3,
}

impl DiscreteModel {
    fn advance(&self, state: &Vector3, net_input_v: f64) -> Vector3 {
        self.ad * state + self.bd * net_input_v
    }
}

/// The feed-axis plant. Build with [`Plant::new`]; advance with [`Plant::step`].
/// The discretisations one period needs: the whole period (linear, no delay), and per segment
/// (the delay δ under the previous command, the rest under the new one) the segment and its
/// friction sub-step, with the sub-step counts.
#[derive(Clone, Copy, Debug)]
struct Models {
    period: DiscreteModel,
    segments: [Segment; 2],
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    whole: DiscreteModel,
    substep: DiscreteModel,
    substeps: u32,
    /// A zero-length segment (no delay) is skipped.
    empty: bool,
}

#[derive(Clone, Debug)]
pub struct Plant {
    config: PlantConfig,
    models: Models,
    /// The command that holds at the start of the next period, until `command_delay_s` [V].
    held_command_v: f64,
    friction: Friction,
    /// Coulomb/Stribeck friction is on or a workpiece is there; otherwise the plant is linear and
    /// steps a whole period exactly.
    nonlinear_friction: bool,
    /// Thrust summed over the sub-steps of the present period [V].
    thrust_sum_v: f64,
    cut: Chip,
    state: Vector3,
    last: PlantState,
    measured_position_m: f64,
    external_disturbance_v: f64,
    noise: GaussianNoise,
    /// Time at the last (re)configuration, plus whole periods since: no drift from summing periods.
    time_base_s: f64,
    steps_since_base: u64,
    nan_commands: u64,
}

fn continuous_model(config: &PlantConfig) -> (Matrix3, f64) {
    let b0 = config.effective_b0_m_per_s3_v();
    // Viscous friction is linear in v, so it is exact inside the matrix: b0·(u − c v) adds b0·c to a0.
    let a0 = config.model.a0 + b0 * config.friction_viscous_v_per_m_s;
    let a1 = config.effective_a1_per_s();
    #[rustfmt::skip]
    let a = Matrix3::new(
        0.0, 1.0, 0.0,
        0.0, 0.0, 1.0,
        0.0, -a0, -a1,
    );
    (a, b0)
}

fn discretize(a: &Matrix3, b0: f64, h_s: f64) -> Result<DiscreteModel, LtiError> {
    // Discretise with a unit input column and scale afterwards: keeps the augmented matrix's norm
    // near that of A·h, so the small position entries keep their relative accuracy.
    let (ad, bd_unit) = zoh_discretize(a, &Vector3::new(0.0, 0.0, 1.0), h_s)?;
    Ok(DiscreteModel { length_s: h_s, ad, bd: bd_unit * b0 })
}

fn models(config: &PlantConfig) -> Result<Models, ConfigError> {
    models_for_delay(config, config.command_delay_s)
}

/// The discretisations of one period for a command acting `delay` after the sample.
fn models_for_delay(config: &PlantConfig, delay: f64) -> Result<Models, ConfigError> {
    let (a, b0) = continuous_model(config);
    let period_s = config.period_s();
    let to_error = |e: LtiError| ConfigError::Invalid {
        name: feed_model::params::GAIN.name,
        reason: format!("the model cannot be discretised at rate_hz = {}: {e}", config.rate_hz),
    };
    let period = discretize(&a, b0, period_s).map_err(to_error)?;
    let mut segments = [Segment { whole: period, substep: period, substeps: 1, empty: true }; 2];
    for (i, length) in [delay, period_s - delay].into_iter().enumerate() {
        if length <= 0.0 {
            continue;
        }
        // The segment's share of the configured sub-steps, at least one.
        let n = ((config.substeps as f64 * length / period_s).ceil() as u32).max(1);
        segments[i] = Segment {
            whole: discretize(&a, b0, length).map_err(to_error)?,
            substep: discretize(&a, b0, length / n as f64).map_err(to_error)?,
            substeps: n,
            empty: false,
        };
    }
    Ok(Models { period, segments })
}

fn friction_of(config: &PlantConfig) -> Friction {
    Friction {
        coulomb_v: config.friction_coulomb_v,
        stribeck_v: config.friction_stribeck_v,
        stribeck_velocity_m_s: config.friction_stribeck_velocity_m_s,
        stick_velocity_m_s: config.friction_stick_velocity_m_s,
    }
}

/// Rounds to the nearest multiple of the step; a step of 0 means no quantisation.
pub fn quantize(value: f64, step: f64) -> f64 {
    if step > 0.0 {
        (value / step).round() * step
    } else {
        value
    }
}

impl Plant {
    /// A plant at rest at `initial_position_m`, time 0.
    pub fn new(config: &PlantConfig) -> Result<Plant, ConfigError> {
        config.validate()?;
        let models = models(config)?;
        let mut plant = Plant {
            config: config.clone(),
            models,
            held_command_v: 0.0,
            friction: friction_of(config),
            nonlinear_friction: config.has_nonlinear_friction() || config.workpiece.present(),
            thrust_sum_v: 0.0,
            cut: config.workpiece.undrilled(),
            state: Vector3::zeros(),
            last: rest_state(0.0, 0.0, false),
            measured_position_m: 0.0,
            external_disturbance_v: 0.0,
            noise: GaussianNoise::new(config.noise_seed),
            time_base_s: 0.0,
            steps_since_base: 0,
            nan_commands: 0,
        };
        plant.reset();
        Ok(plant)
    }

    /// Back to rest at the initial position, time 0, noise generator reseeded, external disturbance
    /// and NaN count cleared.
    pub fn reset(&mut self) {
        self.state = Vector3::new(self.config.initial_position_m, 0.0, 0.0);
        self.time_base_s = 0.0;
        self.steps_since_base = 0;
        self.nan_commands = 0;
        self.external_disturbance_v = 0.0;
        self.held_command_v = 0.0;
        self.cut = self.config.workpiece.undrilled();
        self.noise = GaussianNoise::new(self.config.noise_seed);
        // With friction on, an axis at rest is held unless the disturbance alone breaks it away.
        let disturbance_v = self.total_disturbance_v();
        let stuck = self.nonlinear_friction && !self.friction.can_break_away(-disturbance_v);
        self.last = rest_state(self.config.initial_position_m, disturbance_v, stuck);
        self.measure();
    }

    /// Applies a new configuration, keeping position, velocity, acceleration and time. On error
    /// nothing changes. A new noise seed restarts the noise sequence; the initial position only
    /// matters at the next reset.
    pub fn reconfigure(&mut self, config: &PlantConfig) -> Result<(), ConfigError> {
        config.validate()?;
        let models = models(config)?;
        if config.noise_seed != self.config.noise_seed {
            self.noise = GaussianNoise::new(config.noise_seed);
        }
        self.time_base_s = self.last.time_s;
        self.steps_since_base = 0;
        self.models = models;
        self.friction = friction_of(config);
        self.nonlinear_friction = config.has_nonlinear_friction() || config.workpiece.present();
        // Another workpiece (or the same moved) is a fresh one.
        let w = (&config.workpiece, &self.config.workpiece);
        if (w.0.surface_m, w.0.thickness_m) != (w.1.surface_m, w.1.thickness_m) {
            self.cut = self.cut.fresh_workpiece(config.workpiece.surface_m);
        }
        self.config = config.clone();
        Ok(())
    }

    /// Advances one period (1/rate_hz) with the command held. A NaN command is taken as 0 V and
    /// counted ([`Plant::nan_commands`]); ±∞ saturates.
    pub fn step(&mut self, command_v: f64) -> PlantState {
        let models = self.models;
        self.step_with(command_v, &models)
    }

    /// As [`Plant::step`], but this command acts from `delay_s` after the sample (the previous one
    /// holds until then) whatever `command_delay_s` says: for a delay known only per step, as the
    /// real-time node knows a command's arrival. `delay_s` is clamped to [0, period); the period's
    /// discretisations are made for it (a few matrix exponentials, no allocation).
    pub fn step_with_delay(&mut self, command_v: f64, delay_s: f64) -> PlantState {
        let delay = if delay_s.is_finite() { delay_s.clamp(0.0, self.config.period_s() * (1.0 - 1e-9)) } else { 0.0 };
        if delay == self.config.command_delay_s {
            return self.step(command_v);
        }
        match models_for_delay(&self.config, delay) {
            Ok(models) => self.step_with(command_v, &models),
            // The configured model discretised at validation; only a pathological delay lands here.
            Err(_) => self.step(command_v),
        }
    }

    fn step_with(&mut self, command_v: f64, models: &Models) -> PlantState {
        let command_v = if command_v.is_nan() {
            self.nan_commands += 1;
            0.0
        } else {
            command_v
        };
        let limit_v = self.config.model.command_limit_v;
        let applied_v = command_v.clamp(-limit_v, limit_v);
        let disturbance_v = self.total_disturbance_v();
        let net_drive_v = applied_v - disturbance_v;
        let delayed = !models.segments[0].empty;
        // The previous command holds for the delay, then this one for the rest of the period.
        let drives = [self.held_command_v - disturbance_v, net_drive_v];
        self.held_command_v = applied_v;

        self.thrust_sum_v = 0.0;
        let (friction_v, stuck) = if self.nonlinear_friction {
            let mut sum_v = 0.0;
            let mut count = 0;
            let mut stuck = false;
            for (segment, drive) in models.segments.into_iter().zip(drives) {
                if segment.empty {
                    continue;
                }
                let (f, s) = self.advance_with_friction(drive, &segment);
                sum_v += f * segment.substeps as f64;
                count += segment.substeps;
                stuck = s;
            }
            self.thrust_sum_v /= count.max(1) as f64;
            (sum_v / count.max(1) as f64, stuck)
        } else if delayed {
            for (segment, drive) in models.segments.into_iter().zip(drives) {
                self.state = segment.whole.advance(&self.state, drive);
                self.apply_end_stops();
            }
            (self.viscous_friction_v(), false)
        } else {
            self.state = models.period.advance(&self.state, net_drive_v);
            self.apply_end_stops();
            (self.viscous_friction_v(), false)
        };

        self.steps_since_base += 1;
        self.last = PlantState {
            time_s: self.time_base_s + self.steps_since_base as f64 * self.config.period_s(),
            position_m: self.state[POSITION],
            velocity_m_s: self.state[VELOCITY],
            acceleration_m_s2: self.state[ACCELERATION],
            applied_voltage_v: applied_v,
            friction_v,
            disturbance_v,
            thrust_v: self.thrust_sum_v,
            stuck,
            at_end_stop: self.at_end_stop(),
        };
        self.measure();
        self.last
    }

    /// Sub-steps the period with friction held over each sub-step. Returns the mean friction and
    /// whether the axis ends the period stuck.
    fn advance_with_friction(&mut self, net_drive_v: f64, segment: &Segment) -> (f64, bool) {
        let mut friction_sum_v = 0.0;
        let mut stuck = false;
        for _ in 0..segment.substeps {
            let (friction_v, stuck_now) = self.friction_substep(net_drive_v, &segment.substep);
            self.apply_end_stops();
            if self.config.workpiece.present() {
                self.cut.turn(self.state[POSITION], segment.substep.length_s, self.config.workpiece.lip_period_s());
            }
            friction_sum_v += friction_v + self.viscous_friction_v();
            stuck = stuck_now;
        }
        (friction_sum_v / segment.substeps as f64, stuck)
    }

    fn friction_substep(&mut self, net_drive_v: f64, substep: &DiscreteModel) -> (f64, bool) {
        let velocity_before = self.state[VELOCITY];
        // The thrust acts like the disturbance, held over the sub-step from its start state.
        let w = self.config.workpiece;
        let x_before = self.state[POSITION];
        let thrust_v = if w.present() { w.thrust_in_v(&self.cut, x_before) } else { 0.0 };
        self.thrust_sum_v += thrust_v;
        let net_drive_v = net_drive_v - thrust_v;
        match self.friction.phase(velocity_before, net_drive_v) {
            FrictionPhase::Stuck { friction_v } => {
                self.hold_at_rest();
                (friction_v, true)
            }
            FrictionPhase::Slipping { friction_v } => {
                self.state = substep.advance(&self.state, net_drive_v - friction_v);
                // The velocity reversed inside the sub-step: it passed through rest, where static
                // friction holds the axis unless the drive exceeds breakaway. Without this check a
                // reversal that jumps over the rest band would flip the friction sign back and forth.
                let reversed = velocity_before * self.state[VELOCITY] < 0.0;
                if reversed && !self.friction.can_break_away(net_drive_v) {
                    self.hold_at_rest();
                    return (friction_v, true);
                }
                (friction_v, false)
            }
        }
    }

    fn hold_at_rest(&mut self) {
        self.state[VELOCITY] = 0.0;
        self.state[ACCELERATION] = 0.0;
    }

    fn viscous_friction_v(&self) -> f64 {
        self.config.friction_viscous_v_per_m_s * self.state[VELOCITY]
    }

    /// Inelastic end stops: the position is clamped and any motion into the stop is zeroed.
    fn apply_end_stops(&mut self) {
        let (min, max) = (self.config.stroke_min_m, self.config.stroke_max_m);
        if self.state[POSITION] >= max {
            self.state[POSITION] = max;
            self.state[VELOCITY] = self.state[VELOCITY].min(0.0);
            self.state[ACCELERATION] = self.state[ACCELERATION].min(0.0);
        } else if self.state[POSITION] <= min {
            self.state[POSITION] = min;
            self.state[VELOCITY] = self.state[VELOCITY].max(0.0);
            self.state[ACCELERATION] = self.state[ACCELERATION].max(0.0);
        }
    }

    fn at_end_stop(&self) -> bool {
        self.state[POSITION] <= self.config.stroke_min_m || self.state[POSITION] >= self.config.stroke_max_m
    }

    /// The sensor reading for the current state: noise is added first, then the encoder quantises.
    fn measure(&mut self) {
        let noise_m = if self.config.noise_stddev_m > 0.0 {
            self.config.noise_stddev_m * self.noise.next_standard_normal()
        } else {
            0.0
        };
        self.measured_position_m = quantize(self.state[POSITION] + noise_m, self.config.quantization_m);
    }

    fn total_disturbance_v(&self) -> f64 {
        self.config.disturbance_v + self.external_disturbance_v
    }

    /// The position a sensor reports (quantised, with noise), for the state after the last step.
    pub fn measured_position_m(&self) -> f64 {
        self.measured_position_m
    }

    /// The true state after the last step.
    pub fn state(&self) -> PlantState {
        self.last
    }

    /// Sets the external disturbance input (e.g. drilling thrust), input-referred volts, added to the
    /// `disturbance_v` parameter. Positive opposes positive motion. Takes effect at the next step.
    pub fn set_disturbance_v(&mut self, disturbance_v: f64) -> Result<(), PlantError> {
        if !disturbance_v.is_finite() {
            return Err(PlantError::NonFiniteDisturbance { value_v: disturbance_v });
        }
        self.external_disturbance_v = disturbance_v;
        Ok(())
    }

    /// The external disturbance input last set (without the parameter's constant part).
    pub fn external_disturbance_v(&self) -> f64 {
        self.external_disturbance_v
    }

    /// One step's length, 1/rate_hz.
    pub fn period_s(&self) -> f64 {
        self.config.period_s()
    }

    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// How many NaN commands were replaced by 0 V since start or reset.
    pub fn nan_commands(&self) -> u64 {
        self.nan_commands
    }
}

fn rest_state(position_m: f64, disturbance_v: f64, stuck: bool) -> PlantState {
    PlantState {
        time_s: 0.0,
        position_m,
        velocity_m_s: 0.0,
        acceleration_m_s2: 0.0,
        applied_voltage_v: 0.0,
        friction_v: 0.0,
        disturbance_v,
        thrust_v: 0.0,
        stuck,
        at_end_stop: false,
    }
}
