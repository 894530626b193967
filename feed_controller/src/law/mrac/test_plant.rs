//! Test-only closed loop: the identified plant Gv(s)/s (Eq. 4/5) discretised exactly, with ±10 V
//! saturation, 1 µm position quantisation and optional input-referred friction, and the runners
//! the MRAC unit tests share. Paper units (mm, V, s).

use std::fmt;

use nalgebra::{Complex, Vector3};

use feed_model::{LengthUnit, Millimetre};

use super::zoh::{zoh, Zoh};
use crate::design::{PlantModel, StateSpace3};
use crate::law::{ControlLaw, ReferenceMm};

/// The identified plant, as the nominal model of the laws.
pub(crate) const PLANT: PlantModel = PlantModel::PAPER;
const U_MAX_V: f64 = PLANT.command_limit_v;
const QUANTUM_MM: f64 = 1e-3;
pub(crate) const DT_S: f64 = 1e-3;
/// Friction is a function of velocity: integrate it in 10 sub-steps per control period.
const FRICTION_SUBSTEPS: usize = 10;
const MODEL_ERROR_THRESHOLDS_MM: [f64; 3] = [0.1, 0.01, 2.0 * QUANTUM_MM];
const SINE_AMPLITUDE_MM: f64 = 50.0;
const SINE_OMEGA_RAD_S: f64 = 4.0 * std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Friction {
    Off,
    /// 0.2 V Coulomb + 0.1 V Stribeck (v_s = 5 mm/s), input-referred (errata).
    Paper,
}

pub(crate) struct TestPlant {
    step: Zoh<3>,
    substeps: usize,
    friction: Friction,
    /// [position mm, velocity mm/s, acceleration mm/s²]
    x: Vector3<f64>,
}

impl TestPlant {
    pub(crate) fn new(friction: Friction) -> Self {
        let StateSpace3 { a, b, .. } = PLANT.state_space();
        let substeps = if friction == Friction::Off { 1 } else { FRICTION_SUBSTEPS };
        let step = zoh(&a, &b, DT_S / substeps as f64).expect("the identified plant discretises at any positive period");
        TestPlant { step, substeps, friction, x: Vector3::zeros() }
    }

    fn friction_v(&self) -> f64 {
        let v = self.x[1];
        match self.friction {
            Friction::Off => 0.0,
            Friction::Paper => v.signum() * (0.2 + 0.1 * (-(v / 5.0).powi(2)).exp()) * (v != 0.0) as u8 as f64,
        }
    }

    /// One control period with the (already saturated) command `u_v` plus an input disturbance.
    pub(crate) fn step(&mut self, u_v: f64, disturbance_v: f64) {
        for _ in 0..self.substeps {
            let input = u_v + disturbance_v - self.friction_v();
            self.x = self.step.ad * self.x + self.step.bd * input;
        }
    }

    pub(crate) fn measured_position_mm(&self) -> f64 {
        (self.x[0] / QUANTUM_MM).round() * QUANTUM_MM
    }
}

/// What the closed-loop runners need of a plant (paper units).
pub(crate) trait LoopPlant {
    fn step_v(&mut self, u_v: f64);
    fn measured_mm(&self) -> f64;
}

impl LoopPlant for TestPlant {
    fn step_v(&mut self, u_v: f64) {
        self.step(u_v, 0.0);
    }
    fn measured_mm(&self) -> f64 {
        self.measured_position_mm()
    }
}

/// The colleague's simulator (SI at its boundary; Karnopp stick-slip friction).
impl LoopPlant for feed_plant_sim::Plant {
    fn step_v(&mut self, u_v: f64) {
        self.step(u_v);
    }
    fn measured_mm(&self) -> f64 {
        Millimetre::from_metres(self.measured_position_m())
    }
}

/// feed_plant_sim at 1 kHz with its default 1 µm quantisation, friction on (its defaults
/// 0.2 V + 0.1 V) or off.
pub(crate) fn feed_plant_sim(friction: Friction) -> feed_plant_sim::Plant {
    let mut cfg = feed_plant_sim::PlantConfig { rate_hz: 1.0 / DT_S, ..Default::default() };
    if friction == Friction::Off {
        cfg.friction_coulomb_v = 0.0;
        cfg.friction_stribeck_v = 0.0;
    }
    feed_plant_sim::Plant::new(&cfg).expect("feed_plant_sim config")
}

fn sine_reference(t_s: f64) -> ReferenceMm {
    let (s, c) = (SINE_OMEGA_RAD_S * t_s).sin_cos();
    ReferenceMm {
        position: SINE_AMPLITUDE_MM * s,
        velocity: SINE_AMPLITUDE_MM * SINE_OMEGA_RAD_S * c,
        acceleration: -SINE_AMPLITUDE_MM * SINE_OMEGA_RAD_S * SINE_OMEGA_RAD_S * s,
        ..Default::default()
    }
}

/// What a closed-loop sine run measured.
#[derive(Clone, Debug)]
pub(crate) struct SineRun {
    pub model_error_peak_last_2s_mm: f64,
    pub tracking_error_peak_last_2s_mm: f64,
    /// Last time |y − ym| exceeded 0.1 mm, 0.01 mm and 0.002 mm (two quanta: quantisation level).
    pub last_model_error_above_s: [f64; 3],
    pub theta_norm_max: f64,
    pub command_peak_v: f64,
    pub theta_final: Vec<f64>,
    /// Peak |y − ym| in each consecutive [`WINDOW_S`] of the run (its envelope).
    pub model_error_window_peaks_mm: Vec<f64>,
}

/// Length of the windows of [`SineRun::model_error_window_peaks_mm`]: one period of the 2 Hz sine.
pub(crate) const WINDOW_S: f64 = 0.5;

/// The slowest shrink of the model error's envelope per sine period the adaptive laws must show
/// while they converge (the paper scheme shrinks it by ≤ 0.41 per period, rd3 by ≤ 0.67).
pub(crate) const ENVELOPE_DECAY: f64 = 0.7;

/// The claim "a law that follows its reference model W tracks the sine with the error amplitude
/// A·|1 − W(jω)|" on a run: the peak |r − y| of the last 2 s is within the run's own peak model
/// error (|r − y| and |r − ym| differ by at most |y − ym|) plus one quantum (y is quantised; the
/// sampled peak and the model's discretisation add a few nm). Returns A·|1 − W(jω)|.
pub(crate) fn assert_tracks_as_its_model(run: &SineRun, model_response: impl Fn(f64) -> Complex<f64>) -> f64 {
    let expected_mm = SINE_AMPLITUDE_MM * (1.0 - model_response(SINE_OMEGA_RAD_S)).norm();
    let tolerance_mm = run.model_error_peak_last_2s_mm + QUANTUM_MM;
    assert!(
        (run.tracking_error_peak_last_2s_mm - expected_mm).abs() <= tolerance_mm,
        "{run}: expected {expected_mm:.4} ± {tolerance_mm:.4} mm"
    );
    expected_mm
}

/// Convergence, as a property rather than a time: the model error's envelope (peak per sine
/// period) shrinks by at least [`ENVELOPE_DECAY`] every period from its largest value until it
/// reaches the quantisation level (two quanta), and stays there for the rest of the run. So |e0| is
/// below a threshold e for good within `WINDOW_S · (k_peak + 1 + log(peak / e) / log(1 / decay))`,
/// whatever the run's own time is. Returns the first window at the quantisation level.
pub(crate) fn assert_model_error_converges(run: &SineRun) -> usize {
    let peaks = &run.model_error_window_peaks_mm;
    let floor_mm = MODEL_ERROR_THRESHOLDS_MM[2];
    let start = (0..peaks.len()).max_by(|&i, &j| peaks[i].total_cmp(&peaks[j])).unwrap_or(0);
    let settled = (start..peaks.len()).find(|&i| peaks[i] <= floor_mm).unwrap_or_else(|| panic!("never reached {floor_mm} mm: {peaks:?}"));
    for i in start + 1..=settled {
        assert!(peaks[i] <= ENVELOPE_DECAY * peaks[i - 1], "window {i} does not shrink the envelope enough: {peaks:?}");
    }
    assert!(peaks[settled..].iter().all(|&p| p <= floor_mm), "left the quantisation level after window {settled}: {peaks:?}");
    let bound_s = WINDOW_S * (start as f64 + 1.0 + (peaks[start] / MODEL_ERROR_THRESHOLDS_MM[0]).ln() / (1.0 / ENVELOPE_DECAY).ln());
    assert!(run.last_model_error_above_s[0] <= bound_s, "{run}: above 0.1 mm after the bound {bound_s} s");
    settled
}

impl fmt::Display for SineRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "model error peak(last 2 s) {:.4} mm, tracking error peak(last 2 s) {:.4} mm, \
             |e0| ≤ 0.1 / 0.01 / 0.002 mm after {:.3?} s, max ‖θ‖ {:.3}, peak |u| {:.2} V, θ = {:.4?}",
            self.model_error_peak_last_2s_mm,
            self.tracking_error_peak_last_2s_mm,
            self.last_model_error_above_s,
            self.theta_norm_max,
            self.command_peak_v,
            self.theta_final
        )
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// r = 50 sin(4πt) mm at 1 kHz for `duration_s`, from rest.
pub(crate) fn run_sine<L: ControlLaw>(
    law: &mut L,
    duration_s: f64,
    friction: Friction,
    theta_of: impl Fn(&L) -> Vec<f64>,
) -> SineRun {
    run_sine_on(&mut TestPlant::new(friction), law, duration_s, theta_of)
}

/// [`run_sine`] on any plant.
pub(crate) fn run_sine_on<L: ControlLaw>(
    plant: &mut dyn LoopPlant,
    law: &mut L,
    duration_s: f64,
    theta_of: impl Fn(&L) -> Vec<f64>,
) -> SineRun {
    let steps = (duration_s / DT_S).round() as usize;
    let last_2s = steps - (2.0 / DT_S) as usize;
    let mut run = SineRun {
        model_error_peak_last_2s_mm: 0.0,
        tracking_error_peak_last_2s_mm: 0.0,
        last_model_error_above_s: [0.0; 3],
        theta_norm_max: 0.0,
        command_peak_v: 0.0,
        theta_final: Vec::new(),
        model_error_window_peaks_mm: vec![0.0; (duration_s / WINDOW_S).ceil() as usize],
    };
    let window_steps = (WINDOW_S / DT_S).round() as usize;
    for k in 0..steps {
        let t = k as f64 * DT_S;
        let r = sine_reference(t);
        let y = plant.measured_mm();
        let out = law.update(y, &r);
        let u = out.command_v.clamp(-U_MAX_V, U_MAX_V);
        law.applied(u, out.command_v.abs() > U_MAX_V);
        plant.step_v(u);
        let e0 = (y - out.reference_model_mm).abs();
        let window = &mut run.model_error_window_peaks_mm[k / window_steps];
        *window = window.max(e0);
        for (last, threshold) in run.last_model_error_above_s.iter_mut().zip(MODEL_ERROR_THRESHOLDS_MM) {
            if e0 > threshold + 1e-9 {
                *last = t;
            }
        }
        if k >= last_2s {
            run.model_error_peak_last_2s_mm = run.model_error_peak_last_2s_mm.max(e0);
            run.tracking_error_peak_last_2s_mm = run.tracking_error_peak_last_2s_mm.max((r.position - y).abs());
        }
        run.command_peak_v = run.command_peak_v.max(out.command_v.abs());
        if k % 10 == 0 {
            run.theta_norm_max = run.theta_norm_max.max(norm(&theta_of(law)));
        }
    }
    run.theta_final = theta_of(law);
    run.theta_norm_max = run.theta_norm_max.max(norm(&run.theta_final));
    run
}

/// The sine run with a ±`amplitude_v` square-wave input disturbance at 1 Hz; returns max ‖θ‖.
pub(crate) fn run_with_disturbance<L: ControlLaw>(
    law: &mut L,
    duration_s: f64,
    amplitude_v: f64,
    theta_of: impl Fn(&L) -> Vec<f64>,
) -> f64 {
    let mut plant = TestPlant::new(Friction::Paper);
    let mut worst: f64 = 0.0;
    for k in 0..(duration_s / DT_S).round() as usize {
        let t = k as f64 * DT_S;
        let y = plant.measured_position_mm();
        let out = law.update(y, &sine_reference(t));
        let u = out.command_v.clamp(-U_MAX_V, U_MAX_V);
        law.applied(u, out.command_v.abs() > U_MAX_V);
        let d = amplitude_v * (2.0 * std::f64::consts::PI * t).sin().signum();
        plant.step(u, d);
        worst = worst.max(norm(&theta_of(law)));
        assert!(y.is_finite() && out.command_v.is_finite(), "diverged at t = {t}");
    }
    worst
}

/// What a switch measured: |e0| at the first sample under the new law, |r − y| there (what the
/// aligned reference model must still catch up, at its own speed), the peak |e0| over the run and
/// over its last 0.2 s.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Switch {
    pub model_error_at_switch_mm: f64,
    pub tracking_error_at_switch_mm: f64,
    pub model_error_peak_mm: f64,
    pub model_error_peak_last_200ms_mm: f64,
}

/// Loop gain 0.2·199 ≈ 40 1/s, well below the 188 rad/s resonance (gain margin ≈ 1.7).
const P_GAIN_V_PER_MM: f64 = 0.2;

/// A bumpless switch: 1 s of the sine under a plain P law `u = 0.2·(r − y)` while `law` is fed the
/// same samples and the applied command (as the supervisor feeds inactive laws; its adaptation
/// should be frozen by the caller's config), then `align` with the plant's true velocity and
/// acceleration (as a perfect observer would give) and the last applied command, between
/// samples, and `duration_s` more under `law`.
pub(crate) fn run_switch<L: ControlLaw>(law: &mut L, duration_s: f64) -> Switch {
    let mut plant = TestPlant::new(Friction::Off);
    let mut u = 0.0;
    let before = (1.0 / DT_S) as usize;
    for k in 0..before {
        let r = sine_reference(k as f64 * DT_S);
        let y = plant.measured_position_mm();
        law.update(y, &r);
        u = (P_GAIN_V_PER_MM * (r.position - y)).clamp(-U_MAX_V, U_MAX_V);
        law.applied(u, false);
        plant.step(u, 0.0);
    }
    law.align(plant.measured_position_mm(), plant.x[1], plant.x[2], u);
    let after = (duration_s / DT_S) as usize;
    let mut s = Switch {
        model_error_at_switch_mm: f64::NAN,
        tracking_error_at_switch_mm: f64::NAN,
        model_error_peak_mm: 0.0,
        model_error_peak_last_200ms_mm: 0.0,
    };
    for k in before..before + after {
        let y = plant.measured_position_mm();
        let r = sine_reference(k as f64 * DT_S);
        let out = law.update(y, &r);
        let e0 = (y - out.reference_model_mm).abs();
        if k == before {
            s.model_error_at_switch_mm = e0;
            s.tracking_error_at_switch_mm = (r.position - y).abs();
        }
        s.model_error_peak_mm = s.model_error_peak_mm.max(e0);
        if k + (0.2 / DT_S) as usize >= before + after {
            s.model_error_peak_last_200ms_mm = s.model_error_peak_last_200ms_mm.max(e0);
        }
        let u = out.command_v.clamp(-U_MAX_V, U_MAX_V);
        law.applied(u, out.command_v.abs() > U_MAX_V);
        plant.step(u, 0.0);
    }
    s
}
