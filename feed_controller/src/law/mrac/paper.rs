//! The paper's MRAC scheme as written (Eq. 17–22): see the module documentation of `law::mrac`.

use nalgebra::{Complex, Matrix1, Vector1, Vector2, Vector4};

use super::zoh::{unity_dc_lowpass, zoh, Zoh};
use super::{
    check, check_period, initial_theta, project_onto_ball, validate_common, DerivativeFilter,
    MracConfigError, DEFAULT_THETA_NORM_MAX, MRAC_THETA_CAPACITY,
};
use crate::law::{step_over_gap, ControlLaw, LawOutput, ReferenceMm};

/// Number of adaptive parameters `θ = [c0, c1, d0, d1]`.
const THETA_LEN: usize = 4;

/// Configuration of the paper's scheme. Parameter names of the node in brackets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MracPaperConfig {
    /// M(s) = a0/(s² + a1 s + a0), Eq. 17 [mrac.reference_model.a1, default 600 1/s].
    pub reference_model_a1: f64,
    /// [mrac.reference_model.a0, default 108900 1/s²].
    pub reference_model_a0: f64,
    /// [mrac.adaptation_enabled, default true]; false freezes θ.
    pub adaptation_enabled: bool,
    /// θ(0) = [c0, c1, d0, d1]: the first `theta_initial_len` values [mrac.theta_initial].
    pub theta_initial: [f64; MRAC_THETA_CAPACITY],
    /// 0 (θ(0) = 0) or 4.
    pub theta_initial_len: usize,
    /// σ of the σ-modification [mrac.leakage, default 0 = off].
    pub leakage: f64,
    /// Radius of the θ projection [mrac.theta_norm_max, default 1000].
    pub theta_norm_max: f64,
    /// Pole λ of the filters bλ/(s+λ) on u and y [mrac.paper.lambda, default 10 1/s].
    pub lambda: f64,
    /// Gain bλ of those filters [mrac.paper.b_lambda, default 10 1/s].
    pub b_lambda: f64,
    /// Zero of L(s) = s + a (Eq. 18) [mrac.paper.a, default 300 1/s]; M·L is SPR for 0 < a < a1.
    pub a: f64,
    /// Gradient gain g of Eq. 22 [mrac.paper.adaptation_gain, default 0.3].
    pub adaptation_gain: f64,
}

impl Default for MracPaperConfig {
    fn default() -> Self {
        MracPaperConfig {
            reference_model_a1: 600.0,
            reference_model_a0: 108_900.0,
            adaptation_enabled: true,
            theta_initial: [0.0; MRAC_THETA_CAPACITY],
            theta_initial_len: 0,
            leakage: 0.0,
            theta_norm_max: DEFAULT_THETA_NORM_MAX,
            lambda: 10.0,
            b_lambda: 10.0,
            a: 300.0,
            adaptation_gain: 0.3,
        }
    }
}

impl MracPaperConfig {
    /// The reference model M(jω) = a0/((jω)² + a1·jω + a0) at `w_rad_s`. A law that follows it
    /// tracks a sine of amplitude A with the error amplitude A·|1 − M(jω)|.
    pub fn reference_model_response(&self, w_rad_s: f64) -> Complex<f64> {
        let s = Complex::new(0.0, w_rad_s);
        let (a1, a0) = (self.reference_model_a1, self.reference_model_a0);
        Complex::from(a0) / (s * s + s * a1 + a0)
    }

    /// Checks every field; the first violation is returned.
    pub fn validate(&self) -> Result<(), MracConfigError> {
        validate_common(
            "paper",
            self.reference_model_a1,
            self.reference_model_a0,
            self.leakage,
            self.theta_norm_max,
            &self.theta_initial,
            self.theta_initial_len,
            THETA_LEN,
        )?;
        check("mrac.paper.lambda", self.lambda, self.lambda > 0.0, "must be > 0 (a stable filter pole)")?;
        check("mrac.paper.b_lambda", self.b_lambda, self.b_lambda > 0.0, "must be > 0")?;
        // Eq. 19: Re N(jω) ∝ a0·a + (a1 − a)·ω², positive for all ω (and at ω → ∞) iff 0 < a < a1.
        check(
            "mrac.paper.a",
            self.a,
            self.a > 0.0 && self.a < self.reference_model_a1,
            "must lie in (0, mrac.reference_model.a1) so that M(s)·(s + a) is strictly positive real (Eq. 19)",
        )?;
        check(
            "mrac.paper.adaptation_gain",
            self.adaptation_gain,
            self.adaptation_gain > 0.0,
            "must be > 0",
        )?;
        Ok(())
    }
}

/// The paper's MRAC law. Build with [`MracPaper::new`]; then `update`/`applied` every sample.
#[derive(Clone, Debug)]
pub struct MracPaper {
    dt_s: f64,
    adaptation_gain: f64,
    leakage: f64,
    theta_norm_max: f64,
    adaptation_enabled: bool,
    theta_initial: [f64; THETA_LEN],
    /// Reference model M(s), states [ym, ẏm].
    model: Zoh<2>,
    model_state: Vector2<f64>,
    /// bλ/(s+λ), shared by the u- and y-filters (Eq. 20 with n − 1 = 1).
    lag: Zoh<1>,
    w1: f64,
    w2: f64,
    /// 1/L(s) = 1/(s + a) applied to each regressor component.
    l_inv: Zoh<1>,
    w_over_l: Vector4<f64>,
    theta: Vector4<f64>,
    derivatives: DerivativeFilter,
    // What `update` saw, for `applied` to finish the sample.
    w: Vector4<f64>,
    e0_mm: f64,
    y_mm: f64,
    r_mm: f64,
    sample_valid: bool,
    last_applied_v: f64,
    /// Whether the filter states describe the previous sample (then `update` advances them to
    /// this one, ramping the sampled signals from their previous values); false at the start and
    /// right after `align`, whose states already describe the present sample.
    primed: bool,
    /// (velocity, acceleration, u) of an `align` that completes at the next `update`, on that
    /// sample's measurement.
    pending_align: Option<(f64, f64, f64)>,
}

impl MracPaper {
    /// Builds the law for sample period `dt_s`.
    ///
    /// # Panics
    /// If the configuration or `dt_s` is invalid; use [`MracPaper::try_new`] (or validate first)
    /// where that can happen.
    pub fn new(cfg: &MracPaperConfig, dt_s: f64) -> MracPaper {
        match MracPaper::try_new(cfg, dt_s) {
            Ok(law) => law,
            Err(e) => panic!("MracPaper::new: {e}"),
        }
    }

    /// Validates `cfg` and `dt_s`, then designs every discrete filter.
    pub fn try_new(cfg: &MracPaperConfig, dt_s: f64) -> Result<MracPaper, MracConfigError> {
        cfg.validate()?;
        check_period(dt_s)?;
        let model = unity_dc_lowpass([cfg.reference_model_a0, cfg.reference_model_a1], dt_s)?;
        let lag = zoh(&Matrix1::new(-cfg.lambda), &Vector1::new(cfg.b_lambda), dt_s)?;
        let l_inv = zoh(&Matrix1::new(-cfg.a), &Vector1::new(1.0), dt_s)?;
        let theta_initial = initial_theta::<THETA_LEN>(&cfg.theta_initial, cfg.theta_initial_len);
        Ok(MracPaper {
            dt_s,
            adaptation_gain: cfg.adaptation_gain,
            leakage: cfg.leakage,
            theta_norm_max: cfg.theta_norm_max,
            adaptation_enabled: cfg.adaptation_enabled,
            theta_initial,
            model,
            model_state: Vector2::zeros(),
            lag,
            w1: 0.0,
            w2: 0.0,
            l_inv,
            w_over_l: Vector4::zeros(),
            theta: Vector4::from(theta_initial),
            derivatives: DerivativeFilter::new(dt_s)?,
            w: Vector4::zeros(),
            e0_mm: 0.0,
            y_mm: 0.0,
            r_mm: 0.0,
            sample_valid: false,
            last_applied_v: 0.0,
            primed: false,
            pending_align: None,
        })
    }

    /// θ = [c0, c1, d0, d1].
    pub fn theta(&self) -> &[f64] {
        self.theta.as_slice()
    }

    /// The paper's scheme has no high-frequency-gain estimate: NaN.
    pub fn rho(&self) -> f64 {
        f64::NAN
    }

    /// `false` freezes θ where it is; `true` resumes adaptation.
    pub fn set_adaptation(&mut self, enabled: bool) {
        self.adaptation_enabled = enabled;
    }

    /// θ back to `theta_initial` (filters and reference model untouched).
    pub fn reset_adaptation(&mut self) {
        self.theta = Vector4::from(self.theta_initial);
    }

    /// Reference-model output ym [mm] at the last `update` (its state before `applied`).
    pub fn reference_model_output_mm(&self) -> f64 {
        self.model_state[0]
    }

    /// Reference-model velocity ẏm [mm/s] at the last `update`.
    pub fn reference_model_velocity_mm_s(&self) -> f64 {
        self.model_state[1]
    }

    /// Model error e0 = y − ym [mm] of the last `update`.
    pub fn model_error_mm(&self) -> f64 {
        self.e0_mm
    }

    /// Eq. 22 with leakage, one Euler step of length dt, then the projection.
    fn adapt(&mut self) {
        let theta_dot = -self.adaptation_gain * self.e0_mm * self.w_over_l - self.leakage * self.theta;
        self.theta += theta_dot * self.dt_s;
        project_onto_ball(self.theta.as_mut_slice(), self.theta_norm_max);
    }
}

impl ControlLaw for MracPaper {
    /// Advances the y-filter, 1/L and the reference model to this sample (the sampled signals
    /// ramp from their previous values, see `zoh`), then `u = θᵀw`, `w = [r, w1, y, w2]` (Eq. 20).
    /// A non-finite input skips the sample: the last applied command is returned and nothing
    /// adapts or integrates.
    fn update(&mut self, y_mm: f64, r: &ReferenceMm) -> LawOutput {
        self.sample_valid = y_mm.is_finite() && r.position.is_finite();
        if !self.sample_valid {
            return self.output(self.last_applied_v);
        }
        let pending_align = self.pending_align.take();
        if let (Some((v, a, u)), false) = (pending_align, self.primed) {
            self.init_filters(y_mm, v, a, u);
        }
        let w2 = if self.primed { ramp(&self.lag, self.w2, self.y_mm, y_mm) } else { self.w2 };
        let w = Vector4::new(r.position, self.w1, y_mm, w2);
        if self.primed {
            let l = &self.l_inv;
            self.w_over_l = self.w_over_l * l.ad[0] + self.w * l.bd[0] + (w - self.w) * l.slope[0];
            self.model_state = self.model.step_ramp(&self.model_state, self.r_mm, r.position);
            self.derivatives.step(self.y_mm, y_mm);
        }
        self.w2 = w2;
        self.w = w;
        self.y_mm = y_mm;
        self.r_mm = r.position;
        if let Some((v, a, _)) = pending_align {
            self.align_model(y_mm, v, a);
        }
        self.e0_mm = y_mm - self.model_state[0];
        self.output(self.theta.dot(&w))
    }

    /// Adapts (unless frozen or saturated) and advances the u-filter with the applied command.
    fn applied(&mut self, u_applied_v: f64, saturated: bool) {
        if !self.sample_valid || !u_applied_v.is_finite() {
            return;
        }
        if self.adaptation_enabled && !saturated {
            self.adapt();
        }
        self.w1 = self.lag.ad[0] * self.w1 + self.lag.bd[0] * u_applied_v;
        self.last_applied_v = u_applied_v;
        self.sample_valid = false;
        self.primed = true;
    }

    /// Reference model onto the plant (ym = y, ẏm = v; ÿm follows from r), the u- and y-filters
    /// and 1/L onto their steady states for the present u and y, so e0 = 0 at the switch.
    ///
    /// A law that has been fed every sample (`update` + `applied`, as the supervisor does for
    /// inactive laws) keeps its regressor filters: they already describe the plant's true input
    /// and output. The alignment takes effect at once and is completed at the next `update` on its
    /// own measurement, so e0 = 0 there whether `align` was called before `update` of the same
    /// sample or between samples with the previous one's values.
    fn align(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, u_v: f64) {
        if !self.primed {
            self.init_filters(y_mm, velocity_mm_s, acceleration_mm_s2, u_v);
        }
        self.align_model(y_mm, velocity_mm_s, acceleration_mm_s2);
        self.e0_mm = 0.0;
        self.last_applied_v = u_v;
        self.pending_align = Some((velocity_mm_s, acceleration_mm_s2, u_v));
    }

    /// The reference model, the regressor filters and the derivative filter step over each
    /// missing period (position and reference interpolated, the u-filter on `gap_v`); θ does not
    /// adapt over the gap.
    fn bridge(&mut self, missing: u32, y_mm: f64, r: &ReferenceMm, gap_v: f64) {
        if !self.primed || self.pending_align.is_some() || !y_mm.is_finite() || !r.position.is_finite() || !gap_v.is_finite() {
            return;
        }
        let (from, adapting) = ((self.y_mm, self.r_mm), self.adaptation_enabled);
        self.adaptation_enabled = false;
        step_over_gap(self, missing, from, y_mm, r, gap_v);
        self.adaptation_enabled = adapting;
    }
}

impl MracPaper {
    /// Reference model onto the plant: ym = y, ẏm = v (ÿm follows from r).
    fn align_model(&mut self, y_mm: f64, velocity_mm_s: f64, _acceleration_mm_s2: f64) {
        self.model_state = Vector2::new(y_mm, velocity_mm_s);
    }

    /// Filters of a law that has not been running onto their steady states for the present
    /// u and y (a law fed every sample keeps its own: they describe the plant's true history).
    fn init_filters(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, u_v: f64) {
        let dc = self.lag.bd[0] / (1.0 - self.lag.ad[0]);
        self.w1 = dc * u_v;
        self.w2 = dc * y_mm;
        // The reference is not known here; y stands in for it.
        self.w = Vector4::new(y_mm, self.w1, y_mm, self.w2);
        self.w_over_l = self.w * (self.l_inv.bd[0] / (1.0 - self.l_inv.ad[0]));
        self.derivatives.align(y_mm, velocity_mm_s, acceleration_mm_s2);
        self.y_mm = y_mm;
        self.r_mm = y_mm;
    }
}

/// One sample of a first-order filter whose input ramps from `then` to `now`.
fn ramp(f: &Zoh<1>, x: f64, then: f64, now: f64) -> f64 {
    f.ad[0] * x + f.bd[0] * then + f.slope[0] * (now - then)
}

impl MracPaper {
    fn output(&self, command_v: f64) -> LawOutput {
        LawOutput {
            command_v,
            velocity_mm_s: self.derivatives.velocity_mm_s(),
            acceleration_mm_s2: self.derivatives.acceleration_mm_s2(),
            reference_model_mm: self.model_state[0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::mrac::test_plant::{assert_model_error_converges, assert_tracks_as_its_model, run_sine, Friction, SineRun};

    /// Eq. 19's real part of N(jω) = M(jω)·(jω + a), computed from complex arithmetic.
    fn re_n(a0: f64, a1: f64, a: f64, w: f64) -> f64 {
        // N = a0 (jw + a) / (a0 − w² + j a1 w)
        let (nr, ni) = (a0 * a, a0 * w);
        let (dr, di) = (a0 - w * w, a1 * w);
        (nr * dr + ni * di) / (dr * dr + di * di)
    }

    #[test]
    fn spr_condition_of_eq19_matches_validation() {
        let base = MracPaperConfig::default();
        let grid = (0..2000).map(|i| 10f64.powf(-1.0 + 6.0 * i as f64 / 2000.0));
        for a in [1.0, 300.0, 599.0, 600.0, 700.0] {
            let spr = grid.clone().all(|w| re_n(base.reference_model_a0, base.reference_model_a1, a, w) > 0.0)
                // strictly: ω²·Re N must stay away from 0 as ω → ∞ (relative degree 1)
                && re_n(base.reference_model_a0, base.reference_model_a1, a, 1e7) * 1e14 > 1.0;
            let accepted = MracPaperConfig { a, ..base }.validate().is_ok();
            assert_eq!(spr, accepted, "a = {a}");
        }
    }

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert!(MracPaperConfig::default().validate().is_ok());
        let bad = MracPaperConfig { lambda: -1.0, ..Default::default() };
        let err = bad.validate().unwrap_err();
        assert!(err.to_string().contains("mrac.paper.lambda"), "{err}");
        let bad = MracPaperConfig { theta_initial_len: 3, ..Default::default() };
        assert!(matches!(bad.validate(), Err(MracConfigError::ThetaInitialLength { len: 3, expected: 4, .. })));
        let bad = MracPaperConfig { adaptation_gain: f64::NAN, ..Default::default() };
        assert!(bad.validate().is_err());
        assert!(matches!(MracPaper::try_new(&Default::default(), 0.0), Err(MracConfigError::SamplePeriod(_))));
    }

    #[test]
    fn theta_initial_reset_and_freeze() {
        let mut cfg = MracPaperConfig::default();
        cfg.theta_initial[..4].copy_from_slice(&[1.0, 0.5, -1.0, 0.25]);
        cfg.theta_initial_len = 4;
        let mut law = MracPaper::new(&cfg, 1e-3);
        assert_eq!(law.theta(), &[1.0, 0.5, -1.0, 0.25]);
        let r = ReferenceMm { position: 5.0, ..Default::default() };
        law.set_adaptation(false);
        for _ in 0..100 {
            let u = law.update(0.0, &r).command_v;
            law.applied(u, false);
        }
        assert_eq!(law.theta(), &[1.0, 0.5, -1.0, 0.25], "frozen θ moved");
        law.set_adaptation(true);
        for _ in 0..100 {
            let u = law.update(0.0, &r).command_v;
            law.applied(u, false);
        }
        assert_ne!(law.theta(), &[1.0, 0.5, -1.0, 0.25]);
        law.reset_adaptation();
        assert_eq!(law.theta(), &[1.0, 0.5, -1.0, 0.25]);
        assert!(law.rho().is_nan());
    }

    #[test]
    fn saturated_samples_do_not_adapt() {
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        let r = ReferenceMm { position: 50.0, ..Default::default() };
        for _ in 0..1000 {
            let u = law.update(0.0, &r).command_v;
            law.applied(u.clamp(-10.0, 10.0), true);
        }
        assert_eq!(law.theta(), &[0.0; 4]);
    }

    #[test]
    fn align_zeroes_the_model_error() {
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        law.align(12.5, 30.0, 0.0, 1.5);
        let out = law.update(12.5, &ReferenceMm { position: 12.5, ..Default::default() });
        assert_eq!(out.reference_model_mm, 12.5);
        assert_eq!(law.model_error_mm(), 0.0);
        assert!((out.velocity_mm_s - 30.0).abs() < 1e-12);
    }

    #[test]
    fn align_between_samples_zeroes_the_model_error_at_the_next_one() {
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        law.align(12.5, 30.0, 0.0, 1.5);
        let y_next = 12.5 + 30.0 * 1e-3;
        let out = law.update(y_next, &ReferenceMm { position: 13.0, ..Default::default() });
        assert_eq!(out.reference_model_mm, y_next);
        assert_eq!(law.model_error_mm(), 0.0);
    }

    #[test]
    fn bumpless_switch_in_closed_loop() {
        // From the low-gain point the paper scheme converges to (frozen), after a P law.
        let mut cfg = MracPaperConfig { adaptation_enabled: false, ..Default::default() };
        let mut adapted = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        crate::law::mrac::test_plant::run_sine(&mut adapted, 20.0, Friction::Off, |l| l.theta().to_vec());
        cfg.theta_initial[..4].copy_from_slice(adapted.theta());
        cfg.theta_initial_len = 4;
        let mut law = MracPaper::new(&cfg, 1e-3);
        let s = crate::law::mrac::test_plant::run_switch(&mut law, 1.0);
        println!("paper switch: {s:?}");
        assert_eq!(s.model_error_at_switch_mm, 0.0);
        // After the switch ym runs from y towards r at the model's speed: e0 is bounded by the
        // gap the P law left, and the law (whose filters ran all along) then follows the model.
        assert!(s.model_error_peak_mm < 1.2 * s.tracking_error_at_switch_mm, "{s:?}");
        assert!(s.model_error_peak_last_200ms_mm < 0.05, "{s:?}");
    }

    #[test]
    fn sine_without_friction_follows_the_model() {
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        let run: SineRun = run_sine(&mut law, 20.0, Friction::Off, |l| l.theta().to_vec());
        println!("paper, no friction: {run}");
        assert!(run.model_error_peak_last_2s_mm <= 0.01, "{run}");
        // Any law that follows M(s) has |r − y| = 50·|1 − M(j4π)| at 2 Hz (errata: 3.46 mm).
        // Any law that follows M(s) has |r − y| = 50·|1 − M(j4π)| at 2 Hz (errata: 3.459 mm).
        let expected_mm = assert_tracks_as_its_model(&run, |w| MracPaperConfig::default().reference_model_response(w));
        assert!((expected_mm - 3.459).abs() < 5e-4, "{expected_mm}");
        assert!(run.theta_norm_max < DEFAULT_THETA_NORM_MAX / 10.0, "projection would bind: {run}");
        assert_model_error_converges(&run);
        // Regression value, not an independent figure: this implementation's |e0| falls below
        // 0.1 mm for good at 1.60 s on this plant (the README's table, through feed_sim, agrees).
        assert!((1.59..1.61).contains(&run.last_model_error_above_s[0]), "{run}");
    }

    #[test]
    fn sine_with_friction_stays_bounded() {
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        let run = run_sine(&mut law, 60.0, Friction::Paper, |l| l.theta().to_vec());
        println!("paper, friction: {run}");
        assert!(run.model_error_peak_last_2s_mm < 5.0, "{run}");
        assert!(run.theta_norm_max.is_finite() && run.theta_norm_max < DEFAULT_THETA_NORM_MAX, "{run}");
    }

    #[test]
    fn large_disturbance_keeps_theta_bounded() {
        use crate::law::mrac::test_plant::run_with_disturbance;
        // ±8 V square-wave disturbance with friction for 30 s, g 100× the default, and a radius
        // below the ‖θ‖ ≈ 0.2 the law settles on undisturbed, so the projection must act.
        let radius = 0.15;
        let cfg = MracPaperConfig { adaptation_gain: 30.0, theta_norm_max: radius, ..Default::default() };
        let mut law = MracPaper::new(&cfg, 1e-3);
        let worst = run_with_disturbance(&mut law, 30.0, 8.0, |l| l.theta().to_vec());
        println!("paper, disturbance: max ‖θ‖ = {worst}");
        assert!(worst <= radius + 1e-12, "{worst}");
        assert!(worst > 0.99 * radius, "the projection never acted: {worst}");
    }

    #[test]
    fn leakage_bounds_theta_without_projection() {
        use crate::law::mrac::test_plant::run_with_disturbance;
        let cfg = MracPaperConfig { adaptation_gain: 30.0, leakage: 1.0, theta_norm_max: f64::INFINITY, ..Default::default() };
        let mut law = MracPaper::new(&cfg, 1e-3);
        let worst = run_with_disturbance(&mut law, 30.0, 8.0, |l| l.theta().to_vec());
        println!("paper, disturbance, σ = 1: max ‖θ‖ = {worst}");
        assert!(worst.is_finite() && worst < 10.0, "{worst}");
    }

    #[test]
    fn on_feed_plant_sim_follows_the_model_and_stays_bounded_with_friction() {
        use crate::law::mrac::test_plant::{feed_plant_sim, run_sine_on};
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        let run = run_sine_on(&mut feed_plant_sim(Friction::Off), &mut law, 20.0, |l| l.theta().to_vec());
        println!("paper on feed_plant_sim, no friction: {run}");
        assert!(run.model_error_peak_last_2s_mm <= 0.01, "{run}");
        let mut law = MracPaper::new(&MracPaperConfig::default(), 1e-3);
        let run = run_sine_on(&mut feed_plant_sim(Friction::Paper), &mut law, 60.0, |l| l.theta().to_vec());
        println!("paper on feed_plant_sim, friction: {run}");
        assert!(run.model_error_peak_last_2s_mm < 5.0 && run.theta_norm_max < DEFAULT_THETA_NORM_MAX, "{run}");
    }
}
