//! Issue 11's precision figures: `launch_scripts/params/precision.yaml` through feed_sim on the
//! paper's sine (r = 50 sin 4πt mm, peaks over the last 2 s of 20 s); friction ×k scales paper.yaml's
//! Coulomb and Stribeck together while the compensation keeps its nominal settings; a sine result
//! is the worst over phases a quarter sample apart (where the sampling grid falls must not matter).
//! `markdown()` is the README's precision table (`readme_tables` writes it, its test checks it);
//! `tests/precision.rs` asserts the targets on the same runs.

use std::path::PathBuf;

use crate::{ClosedLoop, SimArgs, SimSetup, StepRecord};

pub const FRICTION_LEVELS: [f64; 4] = [0.0, 0.5, 1.0, 2.0];
pub const PLANTS: [(&str, &str); 4] = [
    ("gain ×0.7", "feed_plant_sim.gain_scale=0.7"),
    ("gain ×1.0", "feed_plant_sim.gain_scale=1.0"),
    ("gain ×1.3", "feed_plant_sim.gain_scale=1.3"),
    ("damping ×2", "feed_plant_sim.damping_scale=2.0"),
];
pub const WARM: &str = "feed_controller.mrac.rd3.warm_start_from_model=true";
pub const COLD: &str = "feed_controller.mrac.rd3.warm_start_from_model=false";
pub const MRAC: &str = "feed_controller.controller=mrac";
pub const SINE_HZ: f64 = 2.0;

pub fn precision_yaml() -> PathBuf {
    crate::params_file("precision.yaml")
}

/// One run's samples, reduced to what the tests judge.
#[derive(Clone, Debug, Default)]
pub struct Run {
    pub label: String,
    /// Peaks over the last 2 s [mm].
    pub tracking_peak_mm: f64,
    pub model_peak_mm: f64,
    /// Peak over the whole run [mm].
    pub model_peak_all_mm: f64,
    /// Last time |e0| ≥ 0.01 mm and ≥ 0.1 mm [s] (0 if never).
    pub last_model_above_10um_s: f64,
    pub last_model_above_100um_s: f64,
    pub saturated_samples: usize,
    pub guard_trips: u64,
    pub fallback_active: bool,
    /// |r − y| over the last 0.5 s [mm].
    pub tracking_peak_last_500ms_mm: f64,
    pub finite: bool,
}

pub fn friction_sets(level: f64) -> [String; 2] {
    [format!("feed_plant_sim.friction.coulomb={}", 0.2 * level), format!("feed_plant_sim.friction.stribeck={}", 0.1 * level)]
}

pub fn rate_sets(rate_hz: f64) -> [String; 2] {
    [format!("feed_controller.rate_hz={rate_hz}"), format!("feed_plant_sim.rate_hz={rate_hz}")]
}

/// A phase shift of `quarters` quarter samples at `rate_hz` [rad].
pub fn phase(quarters: u32, rate_hz: f64) -> f64 {
    std::f64::consts::TAU * SINE_HZ * quarters as f64 / (4.0 * rate_hz)
}

pub fn sine(phase_rad: f64) -> String {
    format!("{{waveform: sine, amplitude: 0.05, frequency: {SINE_HZ}, phase: {phase_rad}}}")
}

pub fn simulate(label: String, sets: &[String], reference: &str, duration_s: f64) -> Run {
    let args = SimArgs {
        params_files: vec![precision_yaml()],
        sets: sets.to_vec(),
        reference_yaml: Some(reference.to_string()),
        duration_s: Some(duration_s),
        ..SimArgs::default()
    };
    let setup = SimSetup::from_args(&args).unwrap_or_else(|e| panic!("{label}: {e}"));
    let mut sim = ClosedLoop::new(&setup).unwrap_or_else(|e| panic!("{label}: {e}"));
    let steps = sim.steps_for(duration_s);
    let mut run = Run { label, finite: true, ..Run::default() };
    for _ in 0..steps {
        let StepRecord { stamp_ns, output: o, .. } = sim.step();
        let t = stamp_ns as f64 * 1e-9;
        let (track_mm, model_mm) = (o.tracking_error_m.abs() * 1e3, o.model_error_m.abs() * 1e3);
        run.finite &= o.command_v.is_finite() && o.position_m.is_finite();
        if t >= duration_s - 2.0 {
            run.tracking_peak_mm = run.tracking_peak_mm.max(track_mm);
            run.model_peak_mm = run.model_peak_mm.max(model_mm);
        }
        if t >= duration_s - 0.5 {
            run.tracking_peak_last_500ms_mm = run.tracking_peak_last_500ms_mm.max(track_mm);
        }
        if model_mm.is_finite() {
            run.model_peak_all_mm = run.model_peak_all_mm.max(model_mm);
            if model_mm >= 0.01 {
                run.last_model_above_10um_s = t;
            }
            if model_mm >= 0.1 {
                run.last_model_above_100um_s = t;
            }
        }
        run.saturated_samples += o.saturated as usize;
        run.guard_trips = o.mrac_guard_trips;
        run.fallback_active = o.mrac_fallback_active;
    }
    run
}

/// The worst run over four phases a quarter sample apart.
pub fn worst_over_phases(label: &str, sets: &[String], rate_hz: f64, duration_s: f64, key: fn(&Run) -> f64) -> Run {
    (0..4)
        .map(|q| simulate(format!("{label}, phase {q}/4 sample"), sets, &sine(phase(q, rate_hz)), duration_s))
        .max_by(|a, b| key(a).total_cmp(&key(b)))
        .unwrap()
}

pub fn sets(base: &[&str], extra: &[String]) -> Vec<String> {
    base.iter().map(|s| s.to_string()).chain(extra.iter().cloned()).collect()
}

/// One row of the table: worst over four phases, per friction level [mm].
fn row(label: &str, base: &[&str], rate_hz: f64, key: fn(&Run) -> f64) -> [f64; 4] {
    FRICTION_LEVELS.map(|level| {
        let mut extra = rate_sets(rate_hz).to_vec();
        extra.extend(friction_sets(level));
        key(&worst_over_phases(&format!("{label}, friction ×{level}"), &sets(base, &extra), rate_hz, 20.0, key))
    })
}

fn tracking(r: &Run) -> f64 {
    r.tracking_peak_mm
}

fn model(r: &Run) -> f64 {
    r.model_peak_mm
}

/// The README's precision table, computed (≈ 100 runs of 20 s, a few seconds in release).
pub fn markdown() -> String {
    let pp = row("PP", &[], 1000.0, tracking);
    let pp2 = row("PP 2 kHz", &[], 2000.0, tracking);
    let pp4 = row("PP 4 kHz", &[], 4000.0, tracking);
    let ls = row("LS-MRAC", &[MRAC], 1000.0, model);
    let ls_cold = row("LS-MRAC θ(0) = 0", &[MRAC, COLD], 1000.0, model);
    let ls2 = row("LS-MRAC 2 kHz", &[MRAC], 2000.0, model);
    let cells = |v: [f64; 4]| v.map(|x| format!("{x:.4} mm")).join(" | ");
    let pair = |a: [f64; 4], b: [f64; 4]| (0..4).map(|i| format!("{:.4} / {:.4} mm", a[i], b[i])).collect::<Vec<_>>().join(" | ");
    format!(
        "| precision.yaml | no friction | ×0.5 | ×1 | ×2 |\n|---|---|---|---|---|\n\
         | pole placement, r − y peak | {} |\n\
         | pole placement at 2 kHz / 4 kHz, r − y | {} |\n\
         | LS-MRAC (warm start), model error y − ym | {} |\n\
         | LS-MRAC from θ(0) = 0, y − ym | {} |\n\
         | LS-MRAC at 2 kHz, y − ym | {} |\n",
        cells(pp),
        pair(pp2, pp4),
        cells(ls),
        cells(ls_cold),
        cells(ls2)
    )
}
