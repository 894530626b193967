//! Lost, late and reordered samples (issue 13), offline: the supervisor closed around the plant
//! simulator (feed_plant_sim, no DDS) with a network between them that loses samples, or delays
//! samples and commands by a jittered transport time so that they overtake each other.
//!
//! The network model is the fault campaign's (`tests/faults.sh`): the plant samples at `t_k`, the
//! sample reaches the controller after the transport delay of its direction; the controller
//! refuses a sample older than one it already answered (the sample gate) and answers the others at
//! once; the command reaches the plant after its own transport delay; at each period the plant
//! applies the newest-stamped command that has arrived (an older stamp is refused, as its
//! authority does) — from its arrival instant when that was after the sample, otherwise from the
//! sample instant; a command a period late brings its plan for this period instead — and when
//! nothing new came, the last command's plan for the next period (from the instant after the
//! sample that the last command took to arrive), then holds that (feed_plant_sim's real-time
//! loop).

use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::Supervisor;
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig};

fn config(changes: &[(&str, Value)]) -> ControllerConfig {
    let mut set = ParamSet::defaults(&PARAMS);
    for (name, value) in changes {
        set.set(name, value).unwrap();
    }
    ControllerConfig::from_params(&set).unwrap()
}

fn plant() -> Plant {
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap()
}

/// xorshift64*: a seeded generator (no dependency), uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// What the network does to each sample `k` and to its answer.
trait Network {
    /// Transport delays of sample `k` to the controller and of its answer back [s]; `None` for
    /// a lost packet.
    fn fate(&mut self, k: usize) -> (Option<f64>, Option<f64>);
}

struct NoFault;
impl Network for NoFault {
    fn fate(&mut self, _: usize) -> (Option<f64>, Option<f64>) {
        (Some(0.0), Some(0.0))
    }
}

/// Every `n`-th sample lost.
struct EveryNth(usize);
impl Network for EveryNth {
    fn fate(&mut self, k: usize) -> (Option<f64>, Option<f64>) {
        (Some(0.0).filter(|_| k % self.0 != self.0 - 1), Some(0.0))
    }
}

/// Each sample and each command lost with probability `p` (the drive holds the last command).
struct RandomLoss(f64, Rng);
impl Network for RandomLoss {
    fn fate(&mut self, _: usize) -> (Option<f64>, Option<f64>) {
        let up = self.1.uniform() >= self.0;
        let down = self.1.uniform() >= self.0;
        (Some(0.0).filter(|_| up), Some(0.0).filter(|_| down))
    }
}

/// Samples lost with probability `up`, commands with probability `down`.
struct Lossy(f64, f64, Rng);
impl Network for Lossy {
    fn fate(&mut self, _: usize) -> (Option<f64>, Option<f64>) {
        let up = self.2.uniform() >= self.0;
        let down = self.2.uniform() >= self.1;
        (Some(0.0).filter(|_| up), Some(0.0).filter(|_| down))
    }
}

/// `delay ± jitter` [s] in each direction, uniform (the relay's model).
struct Jitter {
    delay_s: f64,
    jitter_s: f64,
    rng: Rng,
}
impl Network for Jitter {
    fn fate(&mut self, _: usize) -> (Option<f64>, Option<f64>) {
        let mut d = || self.delay_s + self.jitter_s * (2.0 * self.rng.uniform() - 1.0);
        (Some(d()), Some(d()))
    }
}

#[derive(Debug)]
struct Run {
    /// Peak |r − y| [mm] after the start (t ≥ 1 s).
    peak_error_mm: f64,
    /// Cycles at the command limit after the start.
    saturated: usize,
    /// Largest change of the command from one answered sample to the next after the start [V].
    max_command_step_v: f64,
    /// Samples the controller answered, refused as older, never got.
    answered: usize,
    refused: usize,
    lost: usize,
}

/// `seconds` of the paper's 2 Hz sine at 1 kHz through `net`.
fn run(cfg: &ControllerConfig, seconds: f64, net: &mut impl Network) -> Run {
    let mut sup = Supervisor::new(cfg).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut plant = plant();
    let dt = cfg.period_s;
    let steps = (seconds / dt).round() as usize;
    // In flight: samples (arrival, stamp index, position, the answer's delay) and commands
    // (arrival, stamp index, V, planned V).
    let mut samples: Vec<(f64, usize, f64, Option<f64>)> = Vec::new();
    let mut commands: Vec<(f64, usize, f64, f64)> = Vec::new();
    let mut last_answered: Option<usize> = None;
    let mut last_time = f64::NAN;
    // The drive: the newest stamp applied, the command it holds, the plan still to apply and
    // the delay after its sample at which the last command arrived.
    let (mut newest, mut held_v, mut plan, mut last_delay): (Option<usize>, f64, Option<f64>, f64) = (None, 0.0, None, 0.0);
    let (mut peak, mut saturated, mut answered, mut refused, mut lost) = (0.0f64, 0usize, 0usize, 0usize, 0usize);
    let limit = cfg.model.command_limit_v;
    let (mut last_u, mut max_step) = (f64::NAN, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * dt;
        // The plant samples at t_k.
        match net.fate(k) {
            (Some(up), down) => samples.push((t + up, k, plant.measured_position_m(), down)),
            (None, _) => lost += 1,
        }
        // The plant steps 0.9 of a period after the sample (it waits that long for its answer).
        let step_at = t + 0.9 * dt;
        // Every sample arrived by then, in arrival order, is answered at once (or refused).
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        while samples.first().is_some_and(|s| s.0 <= step_at) {
            let (arrival, j, y, down) = samples.remove(0);
            if last_answered.is_some_and(|l| j <= l) {
                refused += 1;
                continue;
            }
            let time_s = j as f64 * dt;
            let period_s = if last_time.is_finite() { time_s - last_time } else { dt };
            last_time = time_s;
            last_answered = Some(j);
            let out = sup.update(time_s, period_s, y);
            answered += 1;
            if time_s >= 1.0 {
                peak = peak.max(out.tracking_error_m.abs() * 1e3);
                if out.command_v.abs() >= limit {
                    saturated += 1;
                }
                max_step = max_step.max((out.command_v - last_u).abs());
            }
            last_u = out.command_v;
            if let Some(d) = down {
                commands.push((arrival + d, j, out.command_v, out.planned_command_v));
            }
        }
        // The newest-stamped command arrived by then; older stamps are refused.
        let mut fresh = None;
        commands.retain(|&(arrival, j, v, planned)| {
            if arrival > step_at {
                return true;
            }
            if newest.is_none_or(|s| j > s) {
                newest = Some(j);
                fresh = Some((j, v, planned, (arrival - t).max(0.0)));
            }
            false
        });
        let (u, from) = match fresh {
            // The answer to the previous sample, a period late: its plan is this period's.
            Some((j, _, planned, delay)) if j + 1 == k && planned.is_finite() => {
                plan = None;
                (planned, delay)
            }
            Some((j, v, planned, delay)) => {
                plan = Some(planned).filter(|p| p.is_finite() && j == k);
                last_delay = delay;
                (v, delay)
            }
            None => match plan.take() {
                Some(p) => (p, last_delay),
                None => (held_v, 0.0),
            },
        };
        held_v = u;
        plant.step_with_delay(u, from);
    }
    Run { peak_error_mm: peak, saturated, max_command_step_v: max_step, answered, refused, lost }
}

fn paper() -> ControllerConfig {
    config(&[])
}

#[test]
fn every_tenth_sample_lost_tracks_within_one_and_a_half_times_the_loss_free_run() {
    let cfg = paper();
    let base = run(&cfg, 5.0, &mut NoFault);
    let lossy = run(&cfg, 5.0, &mut EveryNth(10));
    eprintln!("no loss {base:?}\nevery 10th lost {lossy:?}");
    assert_eq!((base.saturated, base.answered), (0, 5000));
    assert_eq!(lossy.answered + lossy.lost, 5000);
    assert!(lossy.peak_error_mm <= 1.5 * base.peak_error_mm, "{lossy:?} against {base:?}");
    assert_eq!(lossy.saturated, 0, "a gap saturated the command: {lossy:?}");
    // A gap of two periods taken for one doubled the observer's velocity step: the command
    // jumped 7 V after each gap. Over a two-period gap it changes by two periods' worth.
    assert!(lossy.max_command_step_v <= 2.5 * base.max_command_step_v, "the command jumps after a gap: {lossy:?} against {base:?}");
}

#[test]
fn ten_percent_random_loss_tracks_within_one_and_a_half_times_the_loss_free_run() {
    let cfg = paper();
    let base = run(&cfg, 5.0, &mut NoFault);
    for seed in [1u64, 2, 3] {
        let lossy = run(&cfg, 5.0, &mut RandomLoss(0.1, Rng(0x9e37_79b9_7f4a_7c15 ^ seed)));
        eprintln!("seed {seed}: {lossy:?} (no loss {base:?})");
        assert!(lossy.lost > 300);
        assert!(lossy.peak_error_mm <= 1.5 * base.peak_error_mm, "seed {seed}: {lossy:?} against {base:?}");
        assert_eq!(lossy.saturated, 0, "seed {seed}: a gap saturated the command: {lossy:?}");
        // 18 V before the laws were advanced over gaps; what is left comes from lost commands
        // (the drive held the previous one, the laws believe theirs was applied).
        assert!(lossy.max_command_step_v < 1.5, "seed {seed}: the command jumps after a gap: {lossy:?}");
    }
}

#[test]
fn two_plus_minus_one_ms_jitter_is_stable_within_twice_the_fixed_delay_run() {
    let cfg = paper();
    let fixed = run(&cfg, 5.0, &mut Jitter { delay_s: 2e-3, jitter_s: 0.0, rng: Rng(1) });
    let jittered = run(&cfg, 5.0, &mut Jitter { delay_s: 2e-3, jitter_s: 1e-3, rng: Rng(0x5eed) });
    eprintln!("2 ms fixed {fixed:?}\n2 ± 1 ms {jittered:?}");
    assert!(jittered.refused > 100, "the jitter reorders samples: {jittered:?}");
    assert_eq!(fixed.saturated, 0, "{fixed:?}");
    assert_eq!(jittered.saturated, 0, "{jittered:?}");
    assert!(jittered.peak_error_mm <= 2.0 * fixed.peak_error_mm, "{jittered:?} against {fixed:?}");
}

fn precision() -> Vec<(&'static str, Value)> {
    vec![
        ("observer.kind", Value::string("extended_state")),
        ("pole_placement.feedforward", Value::Bool(true)),
        ("observer.hold_deadband_m", Value::Double(3e-6)),
        ("friction_compensation.mode", Value::string("adaptive")),
        ("friction_compensation.reversal_kick", Value::Double(10.0)),
    ]
}

/// Every law is advanced over the gaps: at 10 % loss of samples and of commands each stays
/// within 1.5× its loss-free peak and never saturates. Before, pole placement with feed-forward and
/// integral action saturated 60 cycles, the relative-degree-3 MRAC 984 (14.7 mm against 4.3 mm).
#[test]
fn every_law_bridges_the_gaps_of_ten_percent_random_loss() {
    let cases: [(&str, Vec<(&str, Value)>); 3] = [
        ("pole placement, feed-forward, integral", vec![("pole_placement.feedforward", Value::Bool(true)), ("pole_placement.integral", Value::Bool(true))]),
        ("mrac rd3", vec![("controller", Value::string("mrac"))]),
        ("mrac paper", vec![("controller", Value::string("mrac")), ("mrac.structure", Value::string("paper"))]),
    ];
    for (name, changes) in cases {
        let cfg = config(&changes);
        let base = run(&cfg, 5.0, &mut NoFault);
        let lossy = run(&cfg, 5.0, &mut RandomLoss(0.1, Rng(0x9e37_79b9_7f4a_7c15 ^ 7)));
        eprintln!("{name}: no loss {base:?}\n  10 % {lossy:?}");
        assert_eq!(base.saturated, 0, "{name}: {base:?}");
        assert_eq!(lossy.saturated, 0, "{name}: {lossy:?}");
        assert!(lossy.peak_error_mm <= 1.5 * base.peak_error_mm, "{name}: {lossy:?} against {base:?}");
    }
}

/// The extended-state observer's laws at 10 % sample loss: the ESO takes each gap as one step of
/// its design for the gap's length. Predicting over the gap and correcting once with the
/// one-period gain, pole placement on the ESO saturated 17 cycles (20 V command steps), with
/// precision.yaml's settings 20 cycles and 1.01 mm against 0.027 mm without loss; now neither
/// saturates, and the command steps after a gap stay within 2.5× the loss-free ones.
/// Not met (README, Reliability): precision.yaml's peak is still 2.7× its loss-free one (0.074
/// mm against 0.027 mm; 0.082 mm when the drive held the last command): its peaks come after
/// gaps at the sine's reversals, where the friction the ESO must catch up with changes fastest.
#[test]
fn the_extended_state_observer_laws_do_not_saturate_at_ten_percent_sample_loss() {
    // (name, changes, saturated cycles at 10 % sample loss before the laws were bridged)
    let cases: [(&str, Vec<(&str, Value)>, usize); 3] = [
        ("pole placement on the ESO", vec![("observer.kind", Value::string("extended_state"))], 1082),
        ("precision.yaml pole placement", precision(), 1083),
        ("precision.yaml mrac least squares", precision_least_squares(), 3258),
    ];
    for (name, changes, before) in cases {
        let cfg = config(&changes);
        let base = run(&cfg, 5.0, &mut NoFault);
        let samples = run(&cfg, 5.0, &mut Lossy(0.1, 0.0, Rng(77)));
        eprintln!("{name}: no loss {base:?}\n  10 % of the samples {samples:?}");
        assert_eq!(base.saturated, 0, "{name}: {base:?}");
        assert_eq!(samples.saturated, 0, "{name}: {samples:?}, {before} saturated cycles before");
        assert!(samples.max_command_step_v <= 2.5 * base.max_command_step_v, "{name}: the command jumps after a gap: {samples:?}");
        // precision.yaml: 0.074 mm against 0.027 mm without its kick (2.7×); on the paper's gains 1.0×
        let loss_free = loss_free_peak_mm(&changes);
        assert!(samples.peak_error_mm <= 3.0 * loss_free, "{name}: {samples:?} against {loss_free} mm");
    }
}

/// The loss-free peak a lossy run is held against: the run's own, or for precision.yaml's pole
/// placement the one without its reversal kick (5 µm with it, 27 µm without): the kick stands
/// down while samples are lost steadily (`supervisor::KICK_MAX_GAP_SHARE`), so under that the
/// laws run as they did without it; it would otherwise hold a ±3 V pulse a period longer when a
/// lost command leaves the drive without a plan (0.15 mm at 10 % loss of samples and commands).
fn loss_free_peak_mm(changes: &[(&'static str, Value)]) -> f64 {
    let own = run(&config(changes), 5.0, &mut NoFault).peak_error_mm;
    let unkicked: Vec<_> = changes.iter().filter(|(name, _)| *name != "friction_compensation.reversal_kick").cloned().collect();
    if unkicked.len() == changes.len() {
        return own;
    }
    let without = run(&config(&unkicked), 5.0, &mut NoFault).peak_error_mm;
    assert!(own <= without, "the kick makes it worse without loss: {own} mm against {without} mm");
    without
}

fn precision_least_squares() -> Vec<(&'static str, Value)> {
    let mut ls = precision();
    ls.extend([
        ("controller", Value::string("mrac")),
        ("mrac.adaptation_law", Value::string("least_squares")),
        ("mrac.friction_regressor", Value::Bool(true)),
    ]);
    ls
}

/// Lost commands: the drive applies the last command's plan for the period whose answer did not
/// come, the laws take their own command as applied. Holding the last command instead, as the
/// drive did before the plan (`planned_command` off), least squares (precision.yaml's MRAC),
/// whose input-error model then takes a command for applied that never was, diverged: 28 mm and
/// 74 saturated cycles at 10 % loss of samples and commands (59 mm and 355 before the guard's
/// restarts trusted θ*); precision.yaml's pole placement
/// peaked at 0.21 mm with a saturated cycle. With the plan both stay within their loss-free
/// figures' reach: 4.10 mm against 4.09 mm, 0.084 mm against 0.027 mm, none saturated.
#[test]
fn the_planned_command_covers_lost_commands() {
    let cases = [
        ("precision.yaml mrac least squares", precision_least_squares(), 1.5),
        ("precision.yaml pole placement", precision(), 3.5),
        ("paper", vec![], 1.5),
    ];
    for (name, changes, ratio) in cases {
        let cfg = config(&changes);
        let base = run(&cfg, 5.0, &mut NoFault);
        let both = run(&cfg, 5.0, &mut RandomLoss(0.1, Rng(0x9e37_79b9_7f4a_7c15 ^ 7)));
        let mut held = changes.clone();
        held.push(("planned_command", Value::Bool(false)));
        let held = run(&config(&held), 5.0, &mut RandomLoss(0.1, Rng(0x9e37_79b9_7f4a_7c15 ^ 7)));
        eprintln!("{name}: no loss {base:?}\n  10 % of samples and commands, planned {both:?}\n  held {held:?}");
        assert_eq!(both.saturated, 0, "{name}: {both:?}");
        let loss_free = loss_free_peak_mm(&changes);
        assert!(both.peak_error_mm <= ratio * loss_free, "{name}: {both:?} against {loss_free} mm ({base:?})");
        // (The paper's loop, whose error is its lag, comes within 0.3 % either way.)
        assert!(both.peak_error_mm <= 1.01 * held.peak_error_mm, "{name}: the plan made it worse: {both:?} against {held:?}");
    }
    // The plan is what makes the difference: least squares with the drive holding diverges.
    let mut held = precision_least_squares();
    held.push(("planned_command", Value::Bool(false)));
    let held = run(&config(&held), 5.0, &mut RandomLoss(0.1, Rng(0x9e37_79b9_7f4a_7c15 ^ 7)));
    assert!(held.saturated > 30 && held.peak_error_mm > 5.0, "{held:?}");
}

/// precision.yaml's gains leave little room for an uncompensated delay: 0.6 ms from the sample to
/// the drive applying the answer (0.3 ms each way) and its loop saturates (1,327 cycles in 5 s);
/// with `delay_compensation_s` at that delay it tracks within 0.005 mm (0.04 mm without the
/// reversal kick). A delay of a period or
/// more (the answer missing its period) it does not survive either way, plan or not (README,
/// Reliability): on such a network the paper's design, or gains made for the delay, apply.
#[test]
fn precision_yaml_needs_its_delay_compensated() {
    let net = || Jitter { delay_s: 0.3e-3, jitter_s: 0.0, rng: Rng(5) };
    let uncompensated = run(&config(&precision()), 5.0, &mut net());
    let mut compensated = precision();
    compensated.push(("delay_compensation_s", Value::Double(0.6e-3)));
    let compensated = run(&config(&compensated), 5.0, &mut net());
    eprintln!("0.6 ms: uncompensated {uncompensated:?}\n  compensated {compensated:?}");
    assert!(uncompensated.saturated > 100, "{uncompensated:?}");
    assert_eq!(compensated.saturated, 0, "{compensated:?}");
    assert!(compensated.peak_error_mm < 0.05, "{compensated:?}");
}
