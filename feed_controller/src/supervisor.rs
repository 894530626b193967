//! What a node runs each cycle, in the manner of a ros2_control controller: built from a validated
//! [`ControllerConfig`] (all design done there), then [`Supervisor::update`] once per sample.
//!
//! Per cycle: the reference generator gives `r, ṙ, r̈`; **every** law (pole placement and both MRAC
//! structures) computes its command from the same measurement; the active one's command, plus a
//! decaying bumpless offset, is saturated and applied; every law is then told the applied command,
//! so each observer and regressor filter always describes the plant's true input and a switch finds
//! them consistent. Inactive MRAC laws do not adapt (their error says nothing about θ while
//! another law drives); they resume adapting when they take over, from θ where it was.
//!
//! A switch or re-tune removes the residual command difference with an offset
//! `u_prev_applied − u_new` that decays with time constant `bumpless.transfer_time_s`: the command
//! does not jump. A non-finite or stale measurement commands 0 V, raises [`Fault`] and integrates
//! nothing; on recovery the laws are re-aligned and the command ramps in from 0 V.
//!
//! `update` allocates nothing, does no I/O and cannot panic (the integration tests count
//! allocations over 10⁵ steps).

use crate::law::mrac::{MracPaper, MracRd3};
use crate::law::pole_placement::PolePlacement;
use crate::law::{ControlLaw, LawOutput, ReferenceMm};
use crate::params::{ConfigError, ControllerConfig};
use crate::reference::{ReferenceError, ReferenceGenerator, ReferenceProfile, ReferenceSample};

pub use crate::params::{ControllerKind, MracStructure};

const MM_PER_M: f64 = 1000.0;

/// Capacity of [`ControllerOutput::theta`].
pub const THETA_OUTPUT_CAPACITY: usize = 8;

/// Why the command is 0 V this cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fault {
    None,
    /// The position was NaN or infinite.
    InvalidMeasurement,
    /// The latest measurement is older than `measurement_timeout_s`.
    MeasurementTimeout,
}

/// One cycle's result, SI. `Copy`, so a node can hand it to a publisher without allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerOutput {
    pub time_s: f64,
    pub reference_m: f64,
    pub reference_velocity_m_s: f64,
    pub position_m: f64,
    /// `r − y` [m].
    pub tracking_error_m: f64,
    /// MRAC reference-model output `ym` [m]; NaN for pole placement.
    pub reference_model_m: f64,
    /// `y − ym` [m]; NaN for pole placement.
    pub model_error_m: f64,
    /// The command sent to the drive, after saturation [V].
    pub command_v: f64,
    /// The command before saturation (law + bumpless offset) [V].
    pub command_unsaturated_v: f64,
    pub saturated: bool,
    /// The bumpless offset included in the command [V] (0 once decayed).
    pub bumpless_offset_v: f64,
    /// The active law's velocity and acceleration estimates [m/s], [m/s²].
    pub velocity_estimate_m_s: f64,
    pub acceleration_estimate_m_s2: f64,
    /// θ of the selected MRAC structure (reported whichever law is active), first `theta_len`.
    pub theta: [f64; THETA_OUTPUT_CAPACITY],
    pub theta_len: usize,
    /// High-frequency-gain estimate ρ of the selected structure (NaN for the paper's scheme).
    pub rho: f64,
    pub controller: ControllerKind,
    pub structure: MracStructure,
    pub fault: Fault,
}

impl ControllerOutput {
    /// The valid part of `theta`.
    pub fn theta(&self) -> &[f64] {
        &self.theta[..self.theta_len.min(THETA_OUTPUT_CAPACITY)]
    }
}

/// The per-cycle state machine a node (or feed_sim) runs.
#[derive(Clone, Debug)]
pub struct Supervisor {
    config: ControllerConfig,
    reference: ReferenceGenerator,
    pole_placement: PolePlacement,
    mrac_paper: MracPaper,
    mrac_rd3: MracRd3,
    /// Bumpless offset currently added to the active law's command [V].
    offset_v: f64,
    /// At the next good sample, set the offset so the command continues from `last_applied_v`.
    pending_bumpless: bool,
    last_applied_v: f64,
    /// Laws must be aligned with the plant at the next good sample (start, after a fault).
    needs_align: bool,
    started: bool,
    last_y_mm: f64,
}

impl Supervisor {
    /// Builds every law from `config` (validated by [`ControllerConfig::from_params`]).
    pub fn new(config: &ControllerConfig) -> Result<Supervisor, ConfigError> {
        let mut sup = Supervisor {
            config: *config,
            reference: ReferenceGenerator::new(config.stroke),
            pole_placement: PolePlacement::new(&config.pole_placement),
            mrac_paper: MracPaper::try_new(&config.mrac_paper, config.period_s)?,
            mrac_rd3: MracRd3::try_new(&config.mrac_rd3, config.period_s)?,
            offset_v: 0.0,
            pending_bumpless: false,
            last_applied_v: 0.0,
            needs_align: true,
            started: false,
            last_y_mm: 0.0,
        };
        sup.set_adaptation_for_roles();
        Ok(sup)
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }
    pub fn active(&self) -> ControllerKind {
        self.config.controller
    }
    pub fn structure(&self) -> MracStructure {
        self.config.mrac_structure
    }
    pub fn reference(&self) -> &ReferenceGenerator {
        &self.reference
    }
    pub fn pole_placement(&self) -> &PolePlacement {
        &self.pole_placement
    }
    pub fn mrac_paper(&self) -> &MracPaper {
        &self.mrac_paper
    }
    pub fn mrac_rd3(&self) -> &MracRd3 {
        &self.mrac_rd3
    }
    /// The command applied at the last cycle [V].
    pub fn last_command_v(&self) -> f64 {
        self.last_applied_v
    }

    /// Swaps in a new configuration between two cycles. Laws whose design changed are rebuilt
    /// (a re-tuned MRAC restarts from `mrac.theta_initial`) and aligned with the plant as the
    /// observer sees it; a change of the active law or of its design is bumpless. On error nothing
    /// changes.
    pub fn reconfigure(&mut self, config: &ControllerConfig) -> Result<(), ConfigError> {
        let old = self.config;
        let rate_changed = config.period_s != old.period_s;
        // Build first, commit after: a failure leaves everything as it was.
        let paper_changed = rate_changed || !same_except_adaptation_flag_paper(&old, config);
        let rd3_changed = rate_changed || !same_except_adaptation_flag_rd3(&old, config);
        let new_paper = if paper_changed { Some(MracPaper::try_new(&config.mrac_paper, config.period_s)?) } else { None };
        let new_rd3 = if rd3_changed { Some(MracRd3::try_new(&config.mrac_rd3, config.period_s)?) } else { None };

        let estimate = self.pole_placement.estimate();
        let (y, v, a, u) = (self.last_y_mm, estimate[1], estimate[2], self.last_applied_v);
        let pp_changed = config.pole_placement != old.pole_placement;
        if pp_changed {
            let mut law = PolePlacement::new(&config.pole_placement);
            law.carry_over(&self.pole_placement);
            self.pole_placement = law;
        }
        if let Some(mut law) = new_paper {
            law.align(y, v, a, u);
            self.mrac_paper = law;
        }
        if let Some(mut law) = new_rd3 {
            law.align(y, v, a, u);
            self.mrac_rd3 = law;
        }

        let old_law = active_law(&old);
        let new_law = active_law(config);
        let switched = old_law != new_law;
        // An MRAC law taking over starts from the plant as it is (ym = y, filters at rest).
        if switched && self.started {
            match new_law {
                ActiveLaw::PolePlacement => {}
                ActiveLaw::MracPaper => self.mrac_paper.align(y, v, a, u),
                ActiveLaw::MracRd3 => self.mrac_rd3.align(y, v, a, u),
            }
        }
        let active_changed = switched
            || match new_law {
                ActiveLaw::PolePlacement => pp_changed,
                ActiveLaw::MracPaper => paper_changed,
                ActiveLaw::MracRd3 => rd3_changed,
            };
        if active_changed && self.started {
            self.pending_bumpless = true;
        }
        self.reference.set_stroke(config.stroke);
        self.config = *config;
        self.set_adaptation_for_roles();
        Ok(())
    }

    /// Follows `profile` from the next cycle on (time 0 there), if it is valid.
    pub fn set_profile(&mut self, profile: &ReferenceProfile) -> Result<(), ReferenceError> {
        self.reference.set_profile(*profile)
    }

    /// Holds `position_m` from the next cycle on, if it is inside the stroke.
    pub fn set_setpoint(&mut self, position_m: f64) -> Result<(), ReferenceError> {
        self.reference.set_setpoint(position_m)
    }

    /// θ of both MRAC structures back to `mrac.theta_initial`.
    pub fn reset_adaptation(&mut self) {
        self.mrac_paper.reset_adaptation();
        self.mrac_rd3.reset_adaptation();
    }

    /// One cycle with a measurement taken now.
    pub fn update(&mut self, time_s: f64, period_s: f64, position_m: f64) -> ControllerOutput {
        self.update_measured(time_s, period_s, position_m, time_s)
    }

    /// One cycle with the latest measurement `position_m`, taken at `measurement_time_s` (same
    /// clock as `time_s`): older than `measurement_timeout_s` counts as no measurement.
    pub fn update_measured(
        &mut self,
        time_s: f64,
        period_s: f64,
        position_m: f64,
        measurement_time_s: f64,
    ) -> ControllerOutput {
        let reference = self.reference.sample(time_s, position_m);
        let fault = if !position_m.is_finite() {
            Fault::InvalidMeasurement
        } else if !(time_s - measurement_time_s <= self.config.measurement_timeout_s) {
            Fault::MeasurementTimeout
        } else {
            Fault::None
        };
        if fault != Fault::None {
            return self.fail_safe(time_s, reference, position_m, fault);
        }

        let y_mm = position_m * MM_PER_M;
        if self.needs_align {
            self.align_all(y_mm);
        }
        let r = ReferenceMm {
            position: reference.position_m * MM_PER_M,
            velocity: reference.velocity_m_s * MM_PER_M,
            acceleration: reference.acceleration_m_s2 * MM_PER_M,
        };
        let pp = self.pole_placement.update(y_mm, &r);
        let paper = self.mrac_paper.update(y_mm, &r);
        let rd3 = self.mrac_rd3.update(y_mm, &r);
        let law = match active_law(&self.config) {
            ActiveLaw::PolePlacement => pp,
            ActiveLaw::MracPaper => paper,
            ActiveLaw::MracRd3 => rd3,
        };
        let law_command_v = if law.command_v.is_finite() { law.command_v } else { 0.0 };
        if self.pending_bumpless {
            self.offset_v = self.last_applied_v - law_command_v;
            self.pending_bumpless = false;
        }
        let unsaturated = law_command_v + self.offset_v;
        let limit = self.config.command_limit_v;
        let command = unsaturated.clamp(-limit, limit);
        let saturated = unsaturated.abs() > limit;

        self.pole_placement.applied(command, saturated);
        self.mrac_paper.applied(command, saturated);
        self.mrac_rd3.applied(command, saturated);

        let offset_now = self.offset_v;
        self.decay_offset(period_s);
        self.last_applied_v = command;
        self.last_y_mm = y_mm;
        self.started = true;
        self.output(time_s, reference, position_m, &law, command, unsaturated, saturated, offset_now, Fault::None)
    }

    fn fail_safe(&mut self, time_s: f64, reference: ReferenceSample, position_m: f64, fault: Fault) -> ControllerOutput {
        self.last_applied_v = 0.0;
        self.offset_v = 0.0;
        // Back from a fault, the laws restart from the plant and the command ramps in from 0 V.
        self.needs_align = true;
        self.pending_bumpless = self.started;
        let law = LawOutput {
            command_v: 0.0,
            velocity_mm_s: f64::NAN,
            acceleration_mm_s2: f64::NAN,
            reference_model_mm: f64::NAN,
        };
        self.output(time_s, reference, position_m, &law, 0.0, 0.0, false, 0.0, fault)
    }

    /// Starts every law from position `y_mm` at rest with the last applied command.
    fn align_all(&mut self, y_mm: f64) {
        let u = self.last_applied_v;
        self.pole_placement.align(y_mm, 0.0, 0.0, u);
        self.mrac_paper.align(y_mm, 0.0, 0.0, u);
        self.mrac_rd3.align(y_mm, 0.0, 0.0, u);
        self.needs_align = false;
    }

    fn decay_offset(&mut self, period_s: f64) {
        if self.offset_v == 0.0 {
            return;
        }
        let tau = self.config.bumpless_transfer_time_s;
        let dt = if period_s.is_finite() && period_s > 0.0 { period_s } else { self.config.period_s };
        if tau > 0.0 {
            self.offset_v *= (-dt / tau).exp();
        }
        // Below a microvolt the offset is gone (and a zero skips the exp from then on).
        if !(tau > 0.0) || self.offset_v.abs() < 1e-6 {
            self.offset_v = 0.0;
        }
    }

    /// Inactive MRAC laws hold θ; the active one adapts if the configuration says so.
    fn set_adaptation_for_roles(&mut self) {
        let active = active_law(&self.config);
        self.mrac_paper.set_adaptation(active == ActiveLaw::MracPaper && self.config.mrac_paper.adaptation_enabled);
        self.mrac_rd3.set_adaptation(active == ActiveLaw::MracRd3 && self.config.mrac_rd3.adaptation_enabled);
    }

    #[allow(clippy::too_many_arguments)]
    fn output(
        &self,
        time_s: f64,
        reference: ReferenceSample,
        position_m: f64,
        law: &LawOutput,
        command_v: f64,
        unsaturated_v: f64,
        saturated: bool,
        offset_v: f64,
        fault: Fault,
    ) -> ControllerOutput {
        let structure = self.config.mrac_structure;
        let (theta_src, rho) = match structure {
            MracStructure::Paper => (self.mrac_paper.theta(), self.mrac_paper.rho()),
            MracStructure::RelativeDegree3 => (self.mrac_rd3.theta(), self.mrac_rd3.rho()),
        };
        let mut theta = [f64::NAN; THETA_OUTPUT_CAPACITY];
        let theta_len = theta_src.len().min(THETA_OUTPUT_CAPACITY);
        theta[..theta_len].copy_from_slice(&theta_src[..theta_len]);
        let reference_model_m = law.reference_model_mm / MM_PER_M;
        ControllerOutput {
            time_s,
            reference_m: reference.position_m,
            reference_velocity_m_s: reference.velocity_m_s,
            position_m,
            tracking_error_m: reference.position_m - position_m,
            reference_model_m,
            model_error_m: position_m - reference_model_m,
            command_v,
            command_unsaturated_v: unsaturated_v,
            saturated,
            bumpless_offset_v: offset_v,
            velocity_estimate_m_s: law.velocity_mm_s / MM_PER_M,
            acceleration_estimate_m_s2: law.acceleration_mm_s2 / MM_PER_M,
            theta,
            theta_len,
            rho,
            controller: self.config.controller,
            structure,
            fault,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ActiveLaw {
    PolePlacement,
    MracPaper,
    MracRd3,
}

fn active_law(config: &ControllerConfig) -> ActiveLaw {
    match (config.controller, config.mrac_structure) {
        (ControllerKind::PolePlacement, _) => ActiveLaw::PolePlacement,
        (ControllerKind::Mrac, MracStructure::Paper) => ActiveLaw::MracPaper,
        (ControllerKind::Mrac, MracStructure::RelativeDegree3) => ActiveLaw::MracRd3,
    }
}

/// Whether the paper-scheme configurations differ only in `adaptation_enabled` (which the
/// supervisor applies with `set_adaptation`, keeping θ).
fn same_except_adaptation_flag_paper(a: &ControllerConfig, b: &ControllerConfig) -> bool {
    let mut a = a.mrac_paper;
    a.adaptation_enabled = b.mrac_paper.adaptation_enabled;
    a == b.mrac_paper
}

fn same_except_adaptation_flag_rd3(a: &ControllerConfig, b: &ControllerConfig) -> bool {
    let mut a = a.mrac_rd3;
    a.adaptation_enabled = b.mrac_rd3.adaptation_enabled;
    a == b.mrac_rd3
}
