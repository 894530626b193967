//! `feed_sim`: the controller and the plant closed in one process, without DDS. It runs the very
//! code the nodes run (`feed_controller::supervisor::Supervisor`, `feed_plant_sim::Plant`) in the
//! order a lockstep DDS run takes: the plant's measurement at `t_k`, the controller's command for
//! it, the plant advanced one period under that command. Deterministic: the same inputs give the same
//! trajectory to the last bit.

pub mod bag;
pub mod precision;
pub mod setup;
pub mod summary;

use feed_controller::params::ControllerConfig;
use feed_controller::supervisor::{ControllerOutput, Supervisor};
use feed_plant_sim::{Plant, PlantConfig, PlantState};

pub use setup::{params_file, parse_cycle_yaml, parse_reference_yaml, ScheduledChange, SetupError, SimArgs, SimSetup, CONTROLLER_NODE, PLANT_NODE};
pub use summary::Summary;

/// Nanoseconds in one loop period: time is kept in integer nanoseconds, as header stamps are, so
/// `feed_sim` and a lockstep DDS run see the very same time values.
pub fn period_ns(rate_hz: f64) -> i64 {
    (1e9 / rate_hz).round() as i64
}

/// One cycle of the closed loop.
#[derive(Clone, Copy, Debug)]
pub struct StepRecord {
    /// The measurement's stamp (simulated time) [ns].
    pub stamp_ns: i64,
    /// The position the sensor reported [m].
    pub measured_m: f64,
    pub output: ControllerOutput,
    /// The plant after the period under `output.command_v`.
    pub plant_after: PlantState,
    /// The drill cycle's phase after this cycle (none without a cycle).
    pub cycle_phase: Option<feed_controller::drill::Phase>,
    /// Whether the controller ran on this sample. Not in a replayed period whose sample the DDS
    /// run's controller never answered (`output` is then the last cycle's).
    pub answered: bool,
}

/// The loop: supervisor + plant + the schedule of parameter changes.
pub struct ClosedLoop {
    supervisor: Supervisor,
    plant: Plant,
    setup: SimSetup,
    period_ns: i64,
    step: u64,
    next_change: usize,
    /// The last commands sent, by step modulo their count: what a replayed period applies.
    sent_v: [f64; SENT_KEPT],
    /// And their plans for the period after (NaN: none).
    planned_v: [f64; SENT_KEPT],
    /// The last cycle's output and its step (a replay skips the controller where the DDS run's
    /// did not answer: the next cycle's period is then the time since this one).
    last: Option<(ControllerOutput, u64)>,
    next_unanswered: usize,
}

/// Commands kept for a replayed period that applies an earlier answer (`--delay-trace`); an
/// older one counts as none (0 V), as the drive's watchdog would have it by then.
const SENT_KEPT: usize = 64;

impl ClosedLoop {
    pub fn new(setup: &SimSetup) -> Result<ClosedLoop, SetupError> {
        let controller = controller_config(&setup.controller_params)?;
        let plant_config = plant_config(&setup.plant_params)?;
        let mut supervisor = Supervisor::new(&controller)
            .map_err(|e| SetupError::Config { node: CONTROLLER_NODE, reason: e.to_string() })?;
        // A cycle takes over from the held first position; otherwise the profile runs.
        if setup.cycle.is_none() {
            supervisor
                .set_profile(&setup.reference)
                .map_err(|e| SetupError::Reference(e.to_string()))?;
        }
        let mut plant = Plant::new(&plant_config).map_err(|e| SetupError::Config { node: PLANT_NODE, reason: e.to_string() })?;
        for _ in 0..setup.rest_periods {
            plant.step(0.0);
        }
        Ok(ClosedLoop {
            supervisor,
            plant,
            setup: setup.clone(),
            period_ns: period_ns(plant_config.rate_hz),
            step: 0,
            next_change: 0,
            sent_v: [0.0; SENT_KEPT],
            planned_v: [f64::NAN; SENT_KEPT],
            last: None,
            next_unanswered: 0,
        })
    }

    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }
    /// For acting between two cycles (a goal, a cancel), as a node's callbacks do.
    pub fn supervisor_mut(&mut self) -> &mut Supervisor {
        &mut self.supervisor
    }
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }
    /// Cycles to cover `duration_s`.
    pub fn steps_for(&self, duration_s: f64) -> u64 {
        (duration_s * 1e9 / self.period_ns as f64).round() as u64
    }

    /// Applies the scheduled changes due at `time_s`, between two cycles, as the parameter service
    /// does. Their validity was checked when the setup was built.
    fn apply_due_changes(&mut self, time_s: f64) {
        while let Some(change) = self.setup.changes.get(self.next_change) {
            if change.at_s > time_s {
                break;
            }
            let change = change.clone();
            self.next_change += 1;
            if change.node == CONTROLLER_NODE {
                if self.setup.controller_params.set_at_runtime(&change.name, &change.value).is_ok() {
                    if let Ok(cfg) = controller_config(&self.setup.controller_params) {
                        let _ = self.supervisor.reconfigure(&cfg);
                    }
                }
            } else if self.setup.plant_params.set_at_runtime(&change.name, &change.value).is_ok() {
                if let Ok(cfg) = plant_config(&self.setup.plant_params) {
                    let _ = self.plant.reconfigure(&cfg);
                }
            }
        }
    }

    /// One cycle: measure at `t_k`, compute the command, advance the plant one period.
    pub fn step(&mut self) -> StepRecord {
        let stamp_ns = self.step as i64 * self.period_ns;
        let time_s = stamp_seconds(stamp_ns);
        self.apply_due_changes(time_s);
        let measured_m = self.plant.measured_position_m();
        let k = self.step as usize;
        let unanswered = &self.setup.unanswered_cycles;
        while unanswered.get(self.next_unanswered).is_some_and(|&u| u < k) {
            self.next_unanswered += 1;
        }
        let answered = self.last.is_none() || unanswered.get(self.next_unanswered) != Some(&k);
        let output = match &self.last {
            Some((last, _)) if !answered => {
                (self.sent_v[k % SENT_KEPT], self.planned_v[k % SENT_KEPT]) = (f64::NAN, f64::NAN);
                *last
            }
            _ => {
                // The period since the last cycle, as a node measures it between two stamps (its
                // last bits decay the bumpless offset after a switch).
                let period_s = match self.last {
                    Some((_, step)) => time_s - stamp_seconds(step as i64 * self.period_ns),
                    None => self.period_ns as f64 * 1e-9,
                };
                let output = self.supervisor.update(time_s, period_s, measured_m);
                (self.sent_v[k % SENT_KEPT], self.planned_v[k % SENT_KEPT]) = (output.command_v, output.planned_command_v);
                self.last = Some((output, self.step));
                output
            }
        };
        let replayed = self.setup.command_timing.as_ref().and_then(|t| t.get(k)).copied();
        let plant_after = match replayed {
            // A DDS run's period: the answer it applied (this sample's or an earlier one, or
            // that one's plan), from when it arrived.
            Some(p) => {
                let lag = usize::try_from(p.lag).ok().filter(|&lag| lag <= k && lag < SENT_KEPT);
                let sent = if p.planned { &self.planned_v } else { &self.sent_v };
                let applied_v = lag.map_or(0.0, |lag| sent[(k - lag) % SENT_KEPT]);
                let applied_v = if applied_v.is_finite() { applied_v } else { 0.0 };
                self.plant.step_with_delay(applied_v, p.delay_s)
            }
            None => self.plant.step(output.command_v),
        };
        self.step += 1;
        let cycle_phase = self.supervisor.cycle().map(|c| c.phase());
        StepRecord { stamp_ns, measured_m, output, plant_after, cycle_phase, answered }
    }
}

/// Seconds of a stamp, computed exactly as a node computes them from a `builtin_interfaces/Time`.
pub fn stamp_seconds(stamp_ns: i64) -> f64 {
    feed_msgs::builtin_interfaces::Time::from_nanos(stamp_ns).to_secs_f64()
}

fn controller_config(p: &feed_params::ParamSet) -> Result<ControllerConfig, SetupError> {
    ControllerConfig::from_params(p).map_err(|e| SetupError::Config { node: CONTROLLER_NODE, reason: e.to_string() })
}

fn plant_config(p: &feed_params::ParamSet) -> Result<PlantConfig, SetupError> {
    PlantConfig::from_params(p).map_err(|e| SetupError::Config { node: PLANT_NODE, reason: e.to_string() })
}

/// A finished run: the series feed_report measures and the summary.
pub struct SimRun {
    pub series: feed_report::Series,
    pub summary: Summary,
}

/// Runs `setup` for its duration (with a cycle: until the cycle's result, at most the duration),
/// calling `on_step` after every cycle (recording, progress).
pub fn run(setup: &SimSetup, mut on_step: impl FnMut(&StepRecord)) -> Result<SimRun, SetupError> {
    let started = std::time::Instant::now();
    let mut sim = ClosedLoop::new(setup)?;
    let steps = sim.steps_for(setup.duration_s);
    let theta_len = feed_controller::params::MracStructure::from_name(setup.controller_params.str("mrac.structure"))
        .map_or(0, |s| s.theta_len());
    let limit_v = setup.plant_params.f64(feed_model::params::COMMAND_LIMIT_V.name);
    let capacity = if setup.cycle.is_some() { steps.min(sim.steps_for(60.0)) } else { steps };
    let mut series = feed_report::Series::with_capacity(capacity as usize, theta_len, limit_v)
        .map_err(|e| SetupError::Config { node: PLANT_NODE, reason: e.to_string() })?;
    let mut last = None;
    let mut cycle_result = None;
    let mut done = 0;
    for k in 0..steps {
        let record = sim.step();
        if record.answered {
            let time_s = stamp_seconds(record.stamp_ns);
            // The series is pushed in time order with finite times: push cannot fail here.
            let _ = series.note_controller(time_s, record.output.controller.name());
            let _ = series.note_drill_phase(time_s, record.output.drill_phase.map_or("", |p| p.name()));
            let _ = series.push(summary::sample_of(time_s, &record.output));
        }
        on_step(&record);
        last = Some(record.output);
        done = k + 1;
        if let Some(goal) = &setup.cycle {
            // The goal arrives after a measurement (it is validated against it): the first, or
            // the one of --cycle-after (a DDS run's goal arrives after whichever sample it does).
            if k == sim.steps_for(setup.cycle_after_s) {
                sim.supervisor_mut().start_cycle(goal).map_err(|e| SetupError::Cycle(format!("goal rejected: {e}")))?;
            } else if let Some(result) = sim.supervisor_mut().take_cycle_result() {
                cycle_result = Some(result);
                break;
            }
        }
    }
    if setup.cycle.is_some() && cycle_result.is_none() {
        return Err(SetupError::Cycle(format!("the cycle did not end within {} s (--duration)", setup.duration_s)));
    }
    let metrics = feed_report::Metrics::compute(&series, feed_report::DEFAULT_WINDOW_S)
        .map_err(|e| SetupError::Config { node: CONTROLLER_NODE, reason: e.to_string() })?;
    let last = last.ok_or(SetupError::Duration(setup.duration_s))?;
    let summary = Summary {
        controller: last.controller.name().to_string(),
        mrac_structure: last.structure.name().to_string(),
        rate_hz: setup.plant_params.f64("rate_hz"),
        duration_s: if setup.cycle.is_some() { done as f64 * sim.period_ns() as f64 * 1e-9 } else { setup.duration_s },
        steps: done,
        metrics,
        end: summary::EndState {
            reference_m: last.reference_m,
            position_m: last.position_m,
            tracking_error_m: last.tracking_error_m,
        },
        cycle: cycle_result.as_ref().map(feed_controller::messages::drill_result),
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    Ok(SimRun { series, summary })
}
