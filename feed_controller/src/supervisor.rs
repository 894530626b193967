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
//! The planned command: with each command goes the one the active law would send at the next
//! sample, were the position there what the pole-placement ESO predicts (it runs whichever law
//! is active); a drive applies it when that sample or its answer is lost, where holding the last
//! command would miss a period's feed-forward and friction-compensation change.
//!
//! Lost samples: when the stamps advance by more than one period, the drive applied the planned
//! command meanwhile (or held the last one: `planned_command` off); every law is first advanced
//! over the missing periods under that command ([`ControlLaw::bridge`]: observers predict or step
//! on the interpolated position, filters and the reference model step, nothing adapts), then
//! takes its usual one-period step to this sample.
//! A gap beyond [`MAX_BRIDGED_PERIODS`] is a stalled loop, not a lost sample: one step, as
//! before; beyond `measurement_timeout_s` the laws restart from the measurement.
//!
//! A switch or re-tune removes the residual command difference with an offset that decays with
//! time constant `bumpless.transfer_time_s`: at the first sample of the new configuration the
//! command is the last one plus the step the outgoing law takes there (a copy of it runs that
//! sample), so the command neither jumps nor stops for a sample where its law was moving it.
//! A non-finite or stale measurement commands 0 V, raises [`Fault`] and integrates nothing; on
//! recovery the laws are re-aligned and the command ramps in from 0 V.
//!
//! The laws work in the paper's units (mm): `update` is the one boundary where the SI measurement and
//! reference become mm and the laws' outputs become SI again ([`Millimetre`]'s conversion, the one
//! the configuration uses for the model).
//!
//! `update` allocates nothing, does no I/O and cannot panic (the integration tests count
//! allocations over 10⁵ steps).

use crate::law::friction_compensation::{motion_sign, FrictionCompensationMode, FrictionCompensator};
use crate::law::reversal_kick::Kick;
use feed_model::{LengthUnit, Millimetre};

use crate::law::mrac::{MracPaper, MracRd3};
use crate::law::pole_placement::{ObserverKind, PolePlacement};
use crate::law::thrust_compensation::ThrustCompensator;
use crate::law::{ControlLaw, FeedforwardReference, LawOutput, ReferenceMm};
use crate::params::{ConfigError, ControllerConfig};
use crate::drill::{AbortReason, DrillCycle, DrillFeedback, DrillGoal, DrillResult, GoalRejection, Phase};
use crate::reference::{ReferenceError, ReferenceGenerator, ReferenceProfile, ReferenceSample};

pub use crate::params::{ControllerKind, MracStructure};

/// Capacity of [`ControllerOutput::theta`].
pub const THETA_OUTPUT_CAPACITY: usize = 8;

/// Measured sample spacing further than this fraction from `1/rate_hz` is flagged.
pub const SAMPLE_PERIOD_TOLERANCE: f64 = 0.05;
/// Samples over which the measured spacing is averaged before it is compared (one late sample is
/// jitter, not a wrong rate).
const SAMPLE_PERIOD_AVERAGE_SAMPLES: f64 = 50.0;

/// The reversal kick stands down while more than this share of the recent samples (the
/// average over `SAMPLE_PERIOD_AVERAGE_SAMPLES`) came after a gap: 1.5 gaps in 50 samples; at
/// 10 % loss it is 0.09, and a single gap raises it to 0.02 (see `reversal_kick`).
pub const KICK_MAX_GAP_SHARE: f64 = 0.03;

pub use crate::law::MAX_BRIDGED_PERIODS;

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
    /// The active law adapts θ (MRAC with adaptation enabled; never pole placement).
    pub adaptation_active: bool,
    pub controller: ControllerKind,
    pub structure: MracStructure,
    pub fault: Fault,
    /// The friction compensation included in the command [V] and its Coulomb amplitude [V].
    pub friction_compensation_v: f64,
    pub friction_coulomb_estimate_v: f64,
    /// The drilling thrust compensation included in the command [V] (`drill.thrust_compensation`).
    pub thrust_compensation_v: f64,
    /// The pole-placement ESO's lumped input-disturbance estimate [V] (residual after the
    /// friction compensation; it runs whichever observer is selected).
    pub disturbance_estimate_v: f64,
    /// The input-referred load beyond the nominal friction [V]: the disturbance estimate plus the
    /// thrust compensation plus what the adaptive friction compensation learnt beyond its
    /// configured amplitude (without the thrust compensation, thrust opposes the feed as friction
    /// does and adaptation takes part of it). The drill cycle's thrust estimate.
    pub thrust_estimate_v: f64,
    /// Mean measured sample spacing [s] and whether the samples come at another rate than
    /// `rate_hz` (by > 5 %; lost samples do not count, see [`Supervisor::sample_period_mismatch`]).
    pub measured_period_s: f64,
    pub sample_period_mismatch: bool,
    /// The MRAC divergence guard: times it tripped since start, and whether its fallback runs.
    pub mrac_guard_trips: u64,
    pub mrac_fallback_active: bool,
    /// The drill cycle's phase after this cycle (None when no cycle runs).
    pub drill_phase: Option<Phase>,
    /// The command planned for the next period [V], for the drive to apply should that period's
    /// sample or this command's successor be lost; NaN when there is none (a fault,
    /// `planned_command` off).
    pub planned_command_v: f64,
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
    /// At the next good sample, set the offset so the command continues from `last_applied_v`
    /// (plus the step of the outgoing law, if there is one).
    pending_bumpless: bool,
    /// The law that drove the axis before a switch or re-tune, as it was then: run once more at
    /// the next sample for the step it would have taken.
    outgoing: Option<OutgoingLaw>,
    last_applied_v: f64,
    /// The active law's own command (without compensation and offset) of the last cycle [V].
    last_law_v: f64,
    /// At the next good sample, restart the reference from the measurement (after a fault or an
    /// interruption).
    restart_reference: bool,
    /// Laws must be aligned with the plant at the next good sample (start, after a fault).
    needs_align: bool,
    started: bool,
    last_y_mm: f64,
    friction: FrictionCompensator,
    thrust: ThrustCompensator,
    /// The compensation applied at the last cycle [V].
    last_friction_v: f64,
    /// The thrust compensation applied at the last cycle [V].
    last_thrust_v: f64,
    /// The net command (as the laws see it) the drive applies over missing periods: the planned
    /// one, or the last one held.
    gap_net_v: f64,
    last_time_s: f64,
    mean_period_s: f64,
    /// The mean spacing per period spanned (a gap of k whole periods counts k times) and the
    /// share of samples that came after a gap: lost samples are no wrong rate.
    mean_sampling_period_s: f64,
    gap_share: f64,
    /// The drill cycle, running or finished with its result not yet taken.
    cycle: Option<DrillCycle>,
    last_position_m: f64,
}

impl Supervisor {
    /// Builds every law from `config` (validated by [`ControllerConfig::from_params`]).
    pub fn new(config: &ControllerConfig) -> Result<Supervisor, ConfigError> {
        let mut sup = Supervisor {
            config: *config,
            reference: ReferenceGenerator::new(config.stroke, config.limits),
            pole_placement: PolePlacement::new(&config.pole_placement),
            mrac_paper: MracPaper::try_new(&config.mrac_paper, config.period_s)?,
            mrac_rd3: MracRd3::try_new(&config.mrac_rd3, config.period_s)?,
            offset_v: 0.0,
            pending_bumpless: false,
            outgoing: None,
            last_applied_v: 0.0,
            last_law_v: f64::NAN,
            restart_reference: false,
            needs_align: true,
            started: false,
            last_y_mm: 0.0,
            friction: FrictionCompensator::new(&config.friction_compensation),
            thrust: ThrustCompensator::new(&config.thrust_compensation),
            last_friction_v: 0.0,
            last_thrust_v: 0.0,
            gap_net_v: 0.0,
            last_time_s: f64::NAN,
            mean_period_s: config.period_s,
            mean_sampling_period_s: config.period_s,
            gap_share: 0.0,
            cycle: None,
            last_position_m: f64::NAN,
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
    /// (a re-tuned MRAC keeps its estimate where it would learn the same, else restarts from
    /// `mrac.theta_initial`) and aligned with the plant as the observer sees it; a change of the
    /// active law or of its design is bumpless. On error nothing changes.
    pub fn reconfigure(&mut self, config: &ControllerConfig) -> Result<(), ConfigError> {
        check_law_for_cycle(config, self.cycle_running())?;
        let old = self.config;
        let rate_changed = config.period_s != old.period_s;
        // Build first, commit after: a failure leaves everything as it was.
        let paper_changed = rate_changed || !same_except_adaptation_flag_paper(&old, config);
        let rd3_changed = rate_changed || !same_except_adaptation_flag_rd3(&old, config);
        let new_paper = if paper_changed { Some(MracPaper::try_new(&config.mrac_paper, config.period_s)?) } else { None };
        let new_rd3 = if rd3_changed { Some(MracRd3::try_new(&config.mrac_rd3, config.period_s)?) } else { None };

        // The law that drives the axis now, before any is rebuilt (kept if the change is
        // bumpless; two changes before a sample keep the first one's).
        let outgoing = (self.started && !self.pending_bumpless).then(|| OutgoingLaw::of(active_law(&old), self));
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
            if !law.carry_over(&self.mrac_rd3) {
                law.align(y, v, a, u);
            }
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
                ActiveLaw::MracRd3 => {
                    self.mrac_rd3.restart_stale_estimate();
                    self.mrac_rd3.align(y, v, a, u)
                }
            }
        }
        let friction_changed = config.friction_compensation != old.friction_compensation;
        if friction_changed {
            self.friction.reconfigure(&config.friction_compensation);
        }
        let thrust_changed = config.thrust_compensation != old.thrust_compensation;
        if thrust_changed {
            if !config.thrust_compensation.enabled {
                self.end_hole();
            }
            self.thrust.reconfigure(&config.thrust_compensation);
        }
        if rate_changed {
            self.mean_period_s = config.period_s;
            self.mean_sampling_period_s = config.period_s;
            self.gap_share = 0.0;
        }
        let active_changed = switched
            || friction_changed
            || thrust_changed
            || match new_law {
                ActiveLaw::PolePlacement => pp_changed,
                ActiveLaw::MracPaper => paper_changed,
                ActiveLaw::MracRd3 => rd3_changed,
            };
        if active_changed && self.started {
            if outgoing.is_some() {
                self.outgoing = outgoing;
            }
            self.pending_bumpless = true;
        }
        self.reference.set_stroke(config.stroke);
        self.reference.set_limits(config.limits);
        self.config = *config;
        self.set_adaptation_for_roles();
        Ok(())
    }

    /// Follows `profile` from the next cycle on (time 0 there), if it is valid and no drill
    /// cycle runs.
    pub fn set_profile(&mut self, profile: &ReferenceProfile) -> Result<(), ReferenceError> {
        self.refuse_during_cycle()?;
        crate::reference::check_followable(profile, self.config.rate_hz)?;
        self.reference.set_profile(*profile)
    }

    /// Moves to `position_m` at the motion limits from the next cycle on, if it is inside the
    /// stroke and no drill cycle runs.
    pub fn set_setpoint(&mut self, position_m: f64) -> Result<(), ReferenceError> {
        self.refuse_during_cycle()?;
        self.reference.set_setpoint(position_m)
    }

    /// After a stall or fault: the reference ramps from the measured state into what it follows,
    /// within the motion limits ([`ReferenceGenerator::restart_from`]).
    pub fn restart_reference_from(&mut self, position_m: f64, velocity_m_s: f64) {
        self.reference.restart_from(position_m, velocity_m_s);
    }

    fn refuse_during_cycle(&self) -> Result<(), ReferenceError> {
        match self.cycle_running() {
            true => Err(ReferenceError::CycleRunning),
            false => Ok(()),
        }
    }

    /// Starts a drill cycle if the goal is valid (against the stroke, the motion limits, the
    /// last measured position): one at a time, or, with `drill.preempt`, the running one ends as
    /// aborted and this one starts. A rejected goal changes nothing.
    pub fn start_cycle(&mut self, goal: &DrillGoal) -> Result<(), GoalRejection> {
        if self.config.controller != ControllerKind::PolePlacement {
            return Err(GoalRejection::NotUnderPolePlacement { controller: self.config.controller.name() });
        }
        let plan = goal.plan(&self.config.drill, &self.config.stroke, &self.config.limits, self.last_position_m)?;
        if let Some(running) = self.cycle.as_mut().filter(|c| !c.finished()) {
            if !self.config.drill.preempt {
                return Err(GoalRejection::Busy);
            }
            running.abort_now(AbortReason::Preempted, self.last_time_s);
        }
        self.cycle = Some(DrillCycle::start(plan, &self.config.drill, self.config.period_s, &mut self.reference));
        self.thrust.start_hole(goal.surface_position_m, goal.feed_rate_m_s);
        Ok(())
    }

    /// Cancels the running cycle: a controlled retract, then the result says cancelled. False
    /// when no cycle runs.
    pub fn cancel_cycle(&mut self) -> bool {
        match self.cycle.as_mut().filter(|c| !c.finished()) {
            Some(c) => {
                c.cancel(&mut self.reference);
                true
            }
            None => false,
        }
    }

    /// Whether a drill cycle runs (its result not yet reached).
    pub fn cycle_running(&self) -> bool {
        self.cycle.as_ref().is_some_and(|c| !c.finished())
    }

    /// The running cycle (phase, feedback), or a finished one whose result was not taken.
    pub fn cycle(&self) -> Option<&DrillCycle> {
        self.cycle.as_ref()
    }

    /// The latest feedback of the cycle.
    pub fn cycle_feedback(&self) -> Option<DrillFeedback> {
        self.cycle.as_ref().and_then(|c| c.feedback())
    }

    /// The result of a finished cycle, once (the cycle is forgotten then).
    pub fn take_cycle_result(&mut self) -> Option<DrillResult> {
        let result = self.cycle.as_ref().and_then(|c| c.result())?;
        self.cycle = None;
        Some(result)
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
        let mut out = self.update_laws(time_s, period_s, position_m, measurement_time_s);
        if out.fault == Fault::None {
            self.last_position_m = position_m;
        }
        if let Some(cycle) = self.cycle.as_mut() {
            cycle.step(&out, &mut self.reference);
            out.drill_phase = Some(cycle.phase()).filter(|_| !cycle.finished());
        }
        if out.fault == Fault::None && self.config.planned_command {
            let (planned_v, planned_net_v) = self.planned_command(time_s);
            if planned_v.is_finite() && planned_net_v.is_finite() {
                out.planned_command_v = planned_v;
                self.gap_net_v = planned_net_v;
            }
        }
        out
    }

    /// The command for the next period, and its net part (without the friction compensation):
    /// the active law one period on, given the position the ESO predicts under the command just
    /// applied, the reference there, and this cycle's offset. The law runs on a copy; nothing of
    /// the supervisor changes.
    fn planned_command(&self, time_s: f64) -> (f64, f64) {
        let y_mm = self.pole_placement.predicted_position_mm();
        if !y_mm.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        let next_s = time_s + self.config.period_s;
        let (r, ahead, kick) = self.reference_mm(next_s, self.reference.peek(next_s));
        let active = active_law(&self.config);
        let law = match active {
            ActiveLaw::PolePlacement => self.pole_placement.clone().update(y_mm, &r),
            ActiveLaw::MracPaper => self.mrac_paper.clone().update(y_mm, &r),
            ActiveLaw::MracRd3 => self.mrac_rd3.clone().update(y_mm, &r),
        };
        let compensation_v = self.friction_command_v(active, &r, &ahead, kick.is_some()) + self.thrust.command_v(Millimetre::to_metres(y_mm));
        let limit = self.config.model.command_limit_v;
        let command = (law.command_v + compensation_v + self.offset_v).clamp(-limit, limit);
        (command, command - compensation_v)
    }

    /// The reference at `time_s` in the laws' terms, with the feed-forward's instants, and the
    /// reference one period on (the friction compensation's sign). The command holds from
    /// t + δ over one period: feed-forward acts at its middle, the friction sign is the one the
    /// axis must have at its end.
    ///
    /// With a reversal kick (`friction_compensation.reversal_kick`) these are the kicked
    /// reference's; `r.position`, `r.velocity` and `r.acceleration` (the error the node
    /// reports, the adaptation's sign, the observer's hold) stay the reference's own.
    fn reference_mm(&self, time_s: f64, reference: ReferenceSample) -> (ReferenceMm, ReferenceSample, Option<Kick>) {
        let dt = self.config.period_s;
        let delay = self.config.delay_compensation_s;
        let kick = self.reversal_kick(time_s + delay);
        let shaped = |sample: ReferenceSample, at_s: f64| kick.map_or(sample, |k| k.shape(sample, at_s));
        let start = shaped(if delay > 0.0 { self.reference.peek(time_s + delay) } else { reference }, time_s + delay);
        let half = shaped(self.reference.peek(time_s + delay + 0.5 * dt), time_s + delay + 0.5 * dt);
        let ahead = shaped(self.reference.peek(time_s + delay + dt), time_s + delay + dt);
        let r = ReferenceMm {
            position: Millimetre::from_metres(reference.position_m),
            velocity: Millimetre::from_metres(reference.velocity_m_s),
            acceleration: Millimetre::from_metres(reference.acceleration_m_s2),
            feedforward: FeedforwardReference {
                position: Millimetre::from_metres(start.position_m),
                velocity: Millimetre::from_metres(start.velocity_m_s),
                acceleration: Millimetre::from_metres(start.acceleration_m_s2),
                mid_velocity: Millimetre::from_metres(half.velocity_m_s),
                mid_acceleration: Millimetre::from_metres(half.acceleration_m_s2),
                mid_jerk: Millimetre::from_metres(ahead.acceleration_m_s2 - start.acceleration_m_s2) / dt,
            },
        };
        (r, ahead, kick)
    }

    /// The kick for a reversal of the reference around the command period from `boundary_s`.
    /// It acts through pole placement's plant-inverse feed-forward (the MRAC laws have none and
    /// do not see it), whichever law drives: a switch from pole placement continues its own step.
    ///
    /// Not while the loop loses samples steadily (more than [`KICK_MAX_GAP_SHARE`] of the recent
    /// ones came after a gap; an odd missed period does not count): a kick is four commands of up
    /// to ±3 V whose sum is nothing, where samples are lost commands are too, and a drive without
    /// a plan holds the last one, a pulse a period longer. Kicking on at 10 % loss of samples and
    /// commands, precision.yaml peaked at 0.15 mm, against 0.084 mm without the kick.
    fn reversal_kick(&self, boundary_s: f64) -> Option<Kick> {
        let kick = self.friction.config().reversal_kick;
        if kick == 0.0 || self.gap_share > KICK_MAX_GAP_SHARE {
            return None;
        }
        let jerk_mm_s3 = kick * self.friction.breakaway_v() * self.config.model.gain;
        Kick::find(|t| self.reference.peek(t), boundary_s, self.config.period_s, Millimetre::to_metres(jerk_mm_s3))
    }

    fn update_laws(&mut self, time_s: f64, period_s: f64, position_m: f64, measurement_time_s: f64) -> ControllerOutput {
        let fault = if !position_m.is_finite() {
            Fault::InvalidMeasurement
        } else if !(time_s - measurement_time_s <= self.config.measurement_timeout_s) {
            Fault::MeasurementTimeout
        } else {
            Fault::None
        };
        let missing = self.missing_periods(period_s);
        if fault == Fault::None {
            if period_s > self.config.measurement_timeout_s && self.started {
                // The loop was interrupted longer than the timeout (this process or the source
                // stalled): the drive's watchdog has zeroed the command meanwhile and the laws'
                // states describe a plant long gone. Restart them from the measurement, from 0 V.
                self.interrupted();
            }
            if self.restart_reference {
                // The time-based reference moved on meanwhile: ramp from where the axis is
                // into it within the motion limits, instead of catching up at full voltage.
                self.reference.restart_from(position_m, 0.0);
                self.restart_reference = false;
            }
        }
        let reference = self.reference.sample(time_s, position_m);
        if fault != Fault::None {
            return self.fail_safe(time_s, reference, position_m, fault);
        }

        let y_mm = Millimetre::from_metres(position_m);
        if self.needs_align {
            self.align_all(y_mm);
        }
        let phase = self.cycle.as_ref().filter(|c| !c.finished()).map(|c| c.phase());
        if !phase.is_some_and(|p| p != Phase::Retract) {
            self.end_hole();
        }
        self.track_sample_period(time_s);
        let (r, ahead, kick) = self.reference_mm(time_s, reference);
        if missing > 0 && missing <= MAX_BRIDGED_PERIODS {
            // Samples were lost (the stamps advanced by more than a period): the drive applied
            // the planned command meanwhile (or held the last); every law is advanced over those
            // periods first, so each observer and filter steps one period to this sample as
            // usual instead of taking the whole gap's motion for one period's (a velocity spike,
            // a command jump).
            let gap_v = self.gap_net_v;
            self.pole_placement.bridge(missing, y_mm, &r, gap_v);
            self.mrac_paper.bridge(missing, y_mm, &r, gap_v);
            self.mrac_rd3.bridge(missing, y_mm, &r, gap_v);
        }
        let pp = self.pole_placement.update(y_mm, &r);
        let paper = self.mrac_paper.update(y_mm, &r);
        let rd3 = self.mrac_rd3.update(y_mm, &r);
        let active = active_law(&self.config);
        let law = match active {
            ActiveLaw::PolePlacement => pp,
            ActiveLaw::MracPaper => paper,
            ActiveLaw::MracRd3 => rd3,
        };
        // The lips turn by whole periods (lost samples included), not by the stamps' spacing:
        // its last bits differ between a node's stamps and feed_sim's, and the chip's bins would
        // follow them.
        let dt = self.config.period_s;
        let feeding_residual_v = (phase == Some(Phase::Feed)).then(|| self.pole_placement.disturbance_estimate_v());
        let thrust = self.thrust.update(position_m, feeding_residual_v, dt, f64::from(missing + 1) * dt);
        // While the lips cut, the residual is thrust: learnt by the thrust model, not as friction.
        if !thrust.cutting {
            self.adapt_friction(active, &r, y_mm, &law);
        }
        let friction_v = self.friction_command_v(active, &r, &ahead, kick.is_some());
        let thrust_v = thrust.command_v;
        let compensation_v = friction_v + thrust_v;
        let law_command_v = if law.command_v.is_finite() { law.command_v + compensation_v } else { 0.0 };
        if self.pending_bumpless {
            // Over a gap the copy would take the gap's motion for one period's: no step then.
            let outgoing_step_v = match self.outgoing.take() {
                Some(mut old) if missing == 0 => Some(old.update(y_mm, &r) - self.last_law_v).filter(|v| v.is_finite()),
                _ => None,
            }
            .unwrap_or(0.0);
            self.offset_v = self.last_applied_v + outgoing_step_v - law_command_v;
            self.pending_bumpless = false;
        }
        let unsaturated = law_command_v + self.offset_v;
        let limit = self.config.model.command_limit_v;
        let command = unsaturated.clamp(-limit, limit);
        let saturated = unsaturated.abs() > limit;

        // The laws see the net input: the compensation cancels friction and thrust their models lack.
        let net = command - compensation_v;
        // Held over a gap unless a plan replaces it (`update_measured`).
        self.gap_net_v = net;
        self.pole_placement.applied(net, saturated);
        self.mrac_paper.applied(net, saturated);
        self.mrac_rd3.applied(net, saturated);
        self.last_friction_v = friction_v;
        self.last_thrust_v = thrust_v;

        let offset_now = self.offset_v;
        self.decay_offset(period_s);
        self.last_applied_v = command;
        self.last_law_v = law.command_v;
        self.last_y_mm = y_mm;
        self.started = true;
        self.output(time_s, reference, position_m, &law, command, unsaturated, saturated, offset_now, Fault::None)
    }

    /// Whole periods missing between the last sample and this one, `period_s` after it (0 before
    /// the start, and for any spacing below 1.5 periods).
    fn missing_periods(&self, period_s: f64) -> u32 {
        let periods = (period_s / self.config.period_s).round();
        if !self.started || !(periods >= 2.0) {
            return 0;
        }
        (periods - 1.0).min(u32::MAX as f64) as u32
    }

    /// Averages the measured sample spacing and flags a disagreement with `rate_hz`.
    fn track_sample_period(&mut self, time_s: f64) {
        let spacing = time_s - self.last_time_s;
        self.last_time_s = time_s;
        if spacing.is_finite() && spacing > 0.0 {
            self.mean_period_s += (spacing - self.mean_period_s) / SAMPLE_PERIOD_AVERAGE_SAMPLES;
            // A gap is a whole number of periods (the stamps of a jittered source are not).
            let ratio = spacing / self.config.period_s;
            let periods = ratio.round().max(1.0);
            let gap = periods >= 2.0 && (ratio - periods).abs() < 0.25 && periods - 1.0 <= MAX_BRIDGED_PERIODS as f64;
            let per_period = if gap { spacing / periods } else { spacing };
            self.mean_sampling_period_s += (per_period - self.mean_sampling_period_s) / SAMPLE_PERIOD_AVERAGE_SAMPLES;
            self.gap_share += (f64::from(u8::from(gap)) - self.gap_share) / SAMPLE_PERIOD_AVERAGE_SAMPLES;
        }
    }

    /// Whether the samples come at another rate than `rate_hz`: their mean spacing, gaps of
    /// whole periods (lost samples, bridged by the laws) counted per period, is more than 5 % off
    /// `1/rate_hz`, or most samples come after such a gap (a source at a fraction of the rate).
    /// At 10 % loss the mean spacing is 1.1 periods: no wrong rate.
    pub fn sample_period_mismatch(&self) -> bool {
        (self.mean_sampling_period_s - self.config.period_s).abs() > SAMPLE_PERIOD_TOLERANCE * self.config.period_s
            || self.gap_share > 0.5
    }

    /// The friction compensation for the coming period. Pole placement follows r, so the sign is
    /// r's one sample ahead; MRAC follows its reference model, so it is ym's (extrapolated one
    /// sample: ẏm + Ts·ÿm). Least squares with the friction regressor compensates by itself.
    /// In a period a reversal kick carries through a reversal, the average over the period.
    fn friction_command_v(&self, active: ActiveLaw, r: &ReferenceMm, ahead: &ReferenceSample, kicked: bool) -> f64 {
        let dt = self.config.period_s;
        if kicked && active == ActiveLaw::PolePlacement {
            let end = (Millimetre::from_metres(ahead.velocity_m_s), Millimetre::from_metres(ahead.acceleration_m_s2));
            return self.friction.period_average_v((r.feedforward.velocity, r.feedforward.acceleration), end);
        }
        let (v, a) = match active {
            ActiveLaw::PolePlacement => (Millimetre::from_metres(ahead.velocity_m_s), Millimetre::from_metres(ahead.acceleration_m_s2)),
            ActiveLaw::MracPaper => (self.mrac_paper.reference_model_velocity_mm_s(), Millimetre::from_metres(ahead.acceleration_m_s2)),
            ActiveLaw::MracRd3 => {
                if self.mrac_rd3.compensates_friction() {
                    return 0.0;
                }
                let (v, a) = self.mrac_rd3.reference_model_motion_mm();
                (v + dt * a, a)
            }
        };
        self.friction.command_v(v, a)
    }

    /// One step of the adaptive friction amplitude: driven by the ESO's residual disturbance
    /// when pole placement runs on it, else by the position error in volts (k1·error).
    fn adapt_friction(&mut self, active: ActiveLaw, r: &ReferenceMm, y_mm: f64, law: &LawOutput) {
        if self.friction.config().mode != FrictionCompensationMode::Adaptive {
            return;
        }
        let k1 = self.pole_placement.design().k[0];
        let sigma = match active {
            ActiveLaw::PolePlacement => match self.pole_placement.design().extensions.observer_kind {
                ObserverKind::ExtendedState => self.pole_placement.disturbance_estimate_v(),
                ObserverKind::ReducedOrder => k1 * (r.position - y_mm),
            },
            ActiveLaw::MracPaper | ActiveLaw::MracRd3 => k1 * (law.reference_model_mm - y_mm),
        };
        if self.last_applied_v.abs() < self.config.model.command_limit_v {
            self.friction.adapt(sigma, motion_sign(r.velocity, r.acceleration), self.config.period_s);
        }
    }

    /// The thrust compensation stops (the cycle left the hole, or it was switched off). Its last
    /// value goes over to the extended-state observer's disturbance estimate, with the inputs its
    /// pending step accounts, so that the command goes on without a step and the observer then
    /// follows the thrust as it goes: dropped at once, the 1.5 V counted twice for a moment (by
    /// the bumpless offset and by the observer, which saw the net input jump) and lunged the axis
    /// 0.25 mm into the material.
    fn end_hole(&mut self) {
        if self.last_thrust_v != 0.0 {
            self.pole_placement.reattribute_input_v(self.last_thrust_v);
            self.last_thrust_v = 0.0;
        }
        self.thrust.end_hole();
    }

    /// The measurement's continuity is lost (its source's clock stepped, the node resynchronised
    /// on it): at the next cycle the laws restart from the measurement as after an interruption,
    /// instead of taking the step for one period's motion.
    pub fn restart_from_measurement(&mut self) {
        self.interrupted();
    }

    /// Back from a fault or an interruption, the laws restart from the plant and the command
    /// ramps in from 0 V.
    fn interrupted(&mut self) {
        self.last_friction_v = 0.0;
        self.last_applied_v = 0.0;
        self.offset_v = 0.0;
        self.needs_align = true;
        self.pending_bumpless = self.started;
        // The laws restart: the command ramps in from 0 V, not on any law's step.
        self.outgoing = None;
        self.last_law_v = f64::NAN;
        self.restart_reference = self.started;
    }

    fn fail_safe(&mut self, time_s: f64, reference: ReferenceSample, position_m: f64, fault: Fault) -> ControllerOutput {
        self.interrupted();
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
        let reference_model_m = Millimetre::to_metres(law.reference_model_mm);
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
            velocity_estimate_m_s: Millimetre::to_metres(law.velocity_mm_s),
            acceleration_estimate_m_s2: Millimetre::to_metres(law.acceleration_mm_s2),
            theta,
            theta_len,
            rho,
            adaptation_active: match active_law(&self.config) {
                ActiveLaw::PolePlacement => false,
                ActiveLaw::MracPaper => self.config.mrac_paper.adaptation_enabled,
                ActiveLaw::MracRd3 => self.config.mrac_rd3.adaptation_enabled,
            },
            controller: self.config.controller,
            structure,
            fault,
            friction_compensation_v: if fault == Fault::None { self.last_friction_v } else { 0.0 },
            thrust_compensation_v: if fault == Fault::None { self.last_thrust_v } else { 0.0 },
            friction_coulomb_estimate_v: self.friction.coulomb_v(),
            disturbance_estimate_v: self.pole_placement.disturbance_estimate_v(),
            thrust_estimate_v: self.pole_placement.disturbance_estimate_v()
                + if fault == Fault::None { self.last_thrust_v + self.friction.learnt_excess_v(self.last_friction_v) } else { 0.0 },
            measured_period_s: self.mean_period_s,
            sample_period_mismatch: self.sample_period_mismatch(),
            mrac_guard_trips: self.mrac_rd3.guard_trips(),
            mrac_fallback_active: self.mrac_rd3.fallback_active(),
            drill_phase: None,
            planned_command_v: f64::NAN,
        }
    }
}

/// Why drill cycles run under pole placement only: measured on precision.yaml + drill.yaml, a
/// cycle started under MRAC aborted in its approach (1.5 mm behind), and a switch to MRAC 3 s
/// into the feed aborted the hole with the axis 26 mm off its reference.
pub const MRAC_DRILLS_OFF_COURSE: &str = "MRAC follows its reference model, whose lag exceeds drill.max_following_error_m at a cycle's speeds (set controller to pole_placement)";

/// The check of a new configuration against a running drill cycle (`cycle_running`): the
/// parameter service's, before it answers, and `reconfigure`'s.
pub fn check_law_for_cycle(config: &ControllerConfig, cycle_running: bool) -> Result<(), ConfigError> {
    if !cycle_running || config.controller == ControllerKind::PolePlacement {
        return Ok(());
    }
    Err(ConfigError::Invalid {
        name: "controller",
        reason: format!(
            "stays pole_placement while a drill cycle runs (cancel the goal first), not {}: {MRAC_DRILLS_OFF_COURSE}",
            config.controller.name()
        ),
    })
}

/// A copy of the law that drove the axis before a switch or re-tune.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // inline, as the laws themselves: a Box would allocate
enum OutgoingLaw {
    PolePlacement(PolePlacement),
    MracPaper(MracPaper),
    MracRd3(MracRd3),
}

impl OutgoingLaw {
    fn of(law: ActiveLaw, sup: &Supervisor) -> OutgoingLaw {
        match law {
            ActiveLaw::PolePlacement => OutgoingLaw::PolePlacement(sup.pole_placement.clone()),
            ActiveLaw::MracPaper => OutgoingLaw::MracPaper(sup.mrac_paper.clone()),
            ActiveLaw::MracRd3 => OutgoingLaw::MracRd3(sup.mrac_rd3.clone()),
        }
    }

    /// Its command at this sample [V].
    fn update(&mut self, y_mm: f64, r: &ReferenceMm) -> f64 {
        match self {
            OutgoingLaw::PolePlacement(law) => law.update(y_mm, r).command_v,
            OutgoingLaw::MracPaper(law) => law.update(y_mm, r).command_v,
            OutgoingLaw::MracRd3(law) => law.update(y_mm, r).command_v,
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
