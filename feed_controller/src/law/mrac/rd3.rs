//! Direct MRAC for the relative-degree-3 position plant (Ioannou & Sun, normalised gradient with a
//! bilinear parametric model): see the module documentation of `law::mrac`.

use nalgebra::{Complex, Matrix2, Matrix3, Matrix5, SMatrix, SVector, Vector2, Vector3, Vector5, Vector6};

use super::least_squares::{LeastSquares, LeastSquaresConfig, LS_LEN};
use super::zoh::{poly_from_real_poles, unity_dc_lowpass, zoh, Zoh};
use crate::law::friction_compensation::motion_sign;
use super::{
    check, check_period, initial_theta, project_onto_ball, validate_common, DerivativeFilter,
    MracConfigError, DEFAULT_THETA_NORM_MAX, MRAC_THETA_CAPACITY,
};
use crate::law::{step_over_gap, ControlLaw, LawOutput, ReferenceMm};

/// `θ = [c0, θ1 (2), θ3, θ2 (2)]`, the order of the regressor `ω = [r, ω1, y, ω2]`.
const THETA_LEN: usize = 6;
/// Wm applied to the regressor components other than r (φ = −Wm·ω; Wm·r is the reference
/// model's own output) and, in the last column, to the applied u (uf = Wm·u).
const WM_BANK: usize = THETA_LEN;
/// Bank columns fed by sampled signals (ramped between samples); the last one (u) is held.
const WM_BANK_SAMPLED: usize = WM_BANK - 1;

/// Configuration of the relative-degree-3 structure. Parameter names of the node in brackets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MracRd3Config {
    /// M(s) = a0/(s² + a1 s + a0) [mrac.reference_model.a1, default 600 1/s].
    pub reference_model_a1: f64,
    /// [mrac.reference_model.a0, default 108900 1/s²].
    pub reference_model_a0: f64,
    /// [mrac.adaptation_enabled, default true]; false freezes θ and ρ.
    pub adaptation_enabled: bool,
    /// θ(0) = [c0, θ1(2), θ3, θ2(2)]: the first `theta_initial_len` values [mrac.theta_initial].
    pub theta_initial: [f64; MRAC_THETA_CAPACITY],
    /// 0 (θ(0) = 0) or 6.
    pub theta_initial_len: usize,
    /// σ of the σ-modification [mrac.leakage, default 0 = off].
    pub leakage: f64,
    /// Radius of the θ projection, also the bound on |ρ| [mrac.theta_norm_max, default 1000].
    pub theta_norm_max: f64,
    /// Double root pf of Λ(s) = (s + pf)² [mrac.rd3.filter_pole, default 300 1/s].
    pub filter_pole: f64,
    /// Extra pole pm of Wm = M(s)·pm/(s + pm) [mrac.rd3.model_pole, default 1000 1/s].
    pub model_pole: f64,
    /// Γ = diag(...) [mrac.rd3.adaptation_gains, default [0.2, 20, 20, 0.2, 0.2, 0.2]].
    pub adaptation_gains: [f64; THETA_LEN],
    /// γ of the ρ law [mrac.rd3.rho_gain, default 2].
    pub rho_gain: f64,
    /// ρ(0) [mrac.rd3.rho_initial, default 0.03224 = half of ρ* = kp/km].
    pub rho_initial: f64,
    /// [mrac.adaptation_law, default gradient].
    pub adaptation_law: AdaptationLaw,
    /// Coulomb regressors (least squares only) [mrac.friction_regressor, default false].
    pub friction_regressor: bool,
    /// [mrac.ls.*].
    pub least_squares: LeastSquaresConfig,
    /// Divergence guard bound on |e0| [mm] (least squares only; 0 = off) [mrac.guard.model_error_max_m].
    pub guard_model_error_max_mm: f64,
    /// [mrac.guard.fallback].
    pub guard_fallback: GuardFallback,
    /// θ*, ρ* of the nominal model: the least-squares scales and the guard's fallback point
    /// (`None`: computed for the paper's model).
    pub nominal: Option<MatchingParameters>,
}

/// `mrac.adaptation_law`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AdaptationLaw {
    Gradient,
    LeastSquares,
}

impl AdaptationLaw {
    pub fn name(self) -> &'static str {
        match self {
            AdaptationLaw::Gradient => "gradient",
            AdaptationLaw::LeastSquares => "least_squares",
        }
    }
    pub fn from_name(name: &str) -> Option<AdaptationLaw> {
        match name {
            "gradient" => Some(AdaptationLaw::Gradient),
            "least_squares" => Some(AdaptationLaw::LeastSquares),
            _ => None,
        }
    }
}

/// `mrac.guard.fallback`: where the divergence guard takes the law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GuardFallback {
    /// Least squares restarted from θ* of the nominal model (P = I, friction terms 0).
    WarmStart,
    /// The gradient law from θ*, ρ* (until reconfigured or reset).
    Gradient,
}

impl GuardFallback {
    pub fn name(self) -> &'static str {
        match self {
            GuardFallback::WarmStart => "warm_start",
            GuardFallback::Gradient => "gradient",
        }
    }
    pub fn from_name(name: &str) -> Option<GuardFallback> {
        match name {
            "warm_start" => Some(GuardFallback::WarmStart),
            "gradient" => Some(GuardFallback::Gradient),
            _ => None,
        }
    }
}

/// How much more a least-squares restart while the axis moves trusts its model-based starting
/// point (θ*) than a start does: P = P(0)/100. At a start the regressors
/// grow from rest while P shrinks. Mid-stroke they are tens of volts at once, and the sine
/// excites only a few directions: c0, θ3 and θ2 can shrink together with little change in the
/// prediction. Under P(0), a switch from pole placement on the paper's sine (precision.yaml)
/// halved them within 0.1 s in 67 of 500 switch instants. The loop then lost its margin: ±10 V
/// and 35 mm off the sine. With P(0)/10 no instant did; /100 also keeps the command's steps at
/// what a frozen θ* gives (3.3 V). The extra confidence fades with the forgetting, in about 1 s.
const MOTION_RESTART_CONFIDENCE: f64 = 100.0;

/// The paper's plant, for a configuration that names no nominal model.
const PAPER_KP: f64 = 7_021_589.65;
const PAPER_DEN: [f64; 3] = [0.0, 35_284.37, 67.3];

impl Default for MracRd3Config {
    fn default() -> Self {
        MracRd3Config {
            reference_model_a1: 600.0,
            reference_model_a0: 108_900.0,
            adaptation_enabled: true,
            theta_initial: [0.0; MRAC_THETA_CAPACITY],
            theta_initial_len: 0,
            leakage: 0.0,
            theta_norm_max: DEFAULT_THETA_NORM_MAX,
            filter_pole: 300.0,
            model_pole: 1000.0,
            adaptation_gains: [0.2, 20.0, 20.0, 0.2, 0.2, 0.2],
            rho_gain: 2.0,
            rho_initial: 0.03224,
            adaptation_law: AdaptationLaw::Gradient,
            friction_regressor: false,
            least_squares: LeastSquaresConfig::default(),
            guard_model_error_max_mm: 20.0,
            guard_fallback: GuardFallback::WarmStart,
            nominal: None,
        }
    }
}

impl MracRd3Config {
    /// Checks every field; the first violation is returned.
    pub fn validate(&self) -> Result<(), MracConfigError> {
        validate_common(
            "relative_degree_3",
            self.reference_model_a1,
            self.reference_model_a0,
            self.leakage,
            self.theta_norm_max,
            &self.theta_initial,
            self.theta_initial_len,
            THETA_LEN,
        )?;
        check("mrac.rd3.filter_pole", self.filter_pole, self.filter_pole > 0.0, "must be > 0 (Λ stable)")?;
        check("mrac.rd3.model_pole", self.model_pole, self.model_pole > 0.0, "must be > 0 (Wm stable)")?;
        for &g in &self.adaptation_gains {
            check("mrac.rd3.adaptation_gains", g, g >= 0.0, "every gain must be ≥ 0 (0 freezes that component)")?;
        }
        check("mrac.rd3.rho_gain", self.rho_gain, self.rho_gain >= 0.0, "must be ≥ 0")?;
        check("mrac.rd3.rho_initial", self.rho_initial, self.rho_initial.abs() <= self.theta_norm_max, "must be finite, |ρ(0)| ≤ mrac.theta_norm_max")?;
        let ls = &self.least_squares;
        check("mrac.ls.forgetting_per_ms", ls.forgetting_per_ms, ls.forgetting_per_ms > 0.0 && ls.forgetting_per_ms <= 1.0, "must be in (0, 1]")?;
        check("mrac.ls.trace_max", ls.trace_max, ls.trace_max > 0.0, "must be > 0")?;
        check("mrac.ls.dead_zone_v", ls.dead_zone_v, ls.dead_zone_v >= 0.0, "must be ≥ 0")?;
        check("mrac.ls.c0_min", ls.c0_min, ls.c0_min > 0.0 && ls.c0_min < ls.c0_max, "must be > 0 and below mrac.ls.c0_max")?;
        check("mrac.ls.c0_max", ls.c0_max, ls.c0_max > 0.0, "must be > 0")?;
        check("mrac.guard.model_error_max_m", self.guard_model_error_max_mm, self.guard_model_error_max_mm >= 0.0, "must be ≥ 0 (0 = off)")?;
        Ok(())
    }

    /// The reference model Wm(jω) = M(jω)·pm/(jω + pm) at `w_rad_s`. A law that follows it tracks
    /// a sine of amplitude A with the error amplitude A·|1 − Wm(jω)|.
    pub fn reference_model_response(&self, w_rad_s: f64) -> Complex<f64> {
        let s = Complex::new(0.0, w_rad_s);
        let [d0, d1, d2] = self.wm_denominator();
        Complex::from(self.km()) / (s * s * s + s * s * d2 + s * d1 + d0)
    }

    /// Denominator of Wm = a0·pm / ((s² + a1 s + a0)(s + pm)), ascending, leading 1 implied.
    fn wm_denominator(&self) -> [f64; 3] {
        let (a1, a0, pm) = (self.reference_model_a1, self.reference_model_a0, self.model_pole);
        [a0 * pm, a0 + a1 * pm, a1 + pm]
    }

    /// High-frequency gain km of Wm (its numerator).
    fn km(&self) -> f64 {
        self.reference_model_a0 * self.model_pole
    }
}

/// The exact model-matching controller parameters for a plant `kp / (s³ + d2 s² + d1 s + d0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchingParameters {
    /// θ* = [c0*, θ1*(2), θ3*, θ2*(2)].
    pub theta: [f64; THETA_LEN],
    /// ρ* = 1/c0* = kp/km.
    pub rho: f64,
}

/// Polynomial product, ascending coefficients, truncated to 6 (degree 5 is enough here).
fn poly_mul(a: &[f64], b: &[f64]) -> [f64; 6] {
    let mut out = [0.0; 6];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            if i + j < 6 {
                out[i + j] += x * y;
            }
        }
    }
    out
}

/// Solves the matching equation (Ioannou & Sun, Eq. 6.3.13, with Zp = Zm = 1, Λ0 = Λ):
///
/// `θ1ᵀα·Rp + kp·(θ2ᵀα + θ3·Λ) = Λ·Rp − Λ·Rm`, `c0 = km/kp`,
///
/// with `α(s) = [pf·s, pf²]`, `Λ = (s + pf)²`, `Rm` the denominator of Wm. `plant_den` is
/// `[d0, d1, d2]` of `Rp = s³ + d2 s² + d1 s + d0`. Coefficients of s⁰…s⁴ give 5 linear equations.
pub fn rd3_matching_parameters(
    plant_gain: f64,
    plant_den: [f64; 3],
    cfg: &MracRd3Config,
) -> Result<MatchingParameters, MracConfigError> {
    cfg.validate()?;
    check("plant gain kp", plant_gain, plant_gain != 0.0, "must be finite and non-zero")?;
    for d in plant_den {
        check("plant denominator", d, true, "coefficients must be finite")?;
    }
    let pf = cfg.filter_pole;
    let rp = [plant_den[0], plant_den[1], plant_den[2], 1.0];
    let lambda = [pf * pf, 2.0 * pf, 1.0];
    let rm = {
        let d = cfg.wm_denominator();
        [d[0], d[1], d[2], 1.0]
    };
    let lambda_rp = poly_mul(&lambda, &rp);
    let lambda_rm = poly_mul(&lambda, &rm);
    let columns = [
        poly_mul(&[0.0, pf], &rp),                  // θ1(1): pf·s·Rp
        poly_mul(&[pf * pf], &rp),                  // θ1(2): pf²·Rp
        poly_mul(&[plant_gain], &lambda),           // θ3: kp·Λ
        poly_mul(&[0.0, plant_gain * pf], &[1.0]),  // θ2(1): kp·pf·s
        poly_mul(&[plant_gain * pf * pf], &[1.0]),  // θ2(2): kp·pf²
    ];
    let a = Matrix5::from_fn(|row, col| columns[col][row]);
    let b = Vector5::from_fn(|row, _| lambda_rp[row] - lambda_rm[row]);
    let x = a.lu().solve(&b).ok_or(MracConfigError::SingularMatching)?;
    let c0 = cfg.km() / plant_gain;
    Ok(MatchingParameters { theta: [c0, x[0], x[1], x[2], x[3], x[4]], rho: 1.0 / c0 })
}

/// The relative-degree-3 MRAC law. Build with [`MracRd3::new`]; then `update`/`applied` per sample.
#[derive(Clone, Debug)]
pub struct MracRd3 {
    dt_s: f64,
    filter_pole: f64,
    gains: Vector6<f64>,
    rho_gain: f64,
    leakage: f64,
    theta_norm_max: f64,
    adaptation_enabled: bool,
    theta_initial: [f64; THETA_LEN],
    /// Whether θ(0) was given (θ* of a model, or values), not θ(0) = 0 (whose c0 least squares
    /// lifts to mrac.ls.c0_min).
    warm_started: bool,
    rho_initial: f64,
    /// Wm in output-derivative coordinates; used for ym (on r) and the φ/uf bank.
    wm: Zoh<3>,
    model_state: Vector3<f64>,
    wm_bank: SMatrix<f64, 3, WM_BANK>,
    /// 1/Λ(s) with states [z, ż]; ω = [pf·ż, pf²·z].
    inv_lambda: Zoh<2>,
    u_filter: Vector2<f64>,
    y_filter: Vector2<f64>,
    theta: Vector6<f64>,
    rho: f64,
    derivatives: DerivativeFilter,
    // What `update` saw, for `applied` to finish the sample.
    omega: Vector6<f64>,
    phi: Vector6<f64>,
    xi: f64,
    epsilon: f64,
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
    // Least squares (see `least_squares`).
    configured_law: AdaptationLaw,
    law: AdaptationLaw,
    friction_regressor: bool,
    ls: LeastSquares,
    /// Friction parameters [Fc, −Fc·θ1] and their regressor at this sample [g, α/Λ·g].
    theta_f: Vector3<f64>,
    omega_f: Vector3<f64>,
    /// 1/Λ filter on g, and Wm on [g (held), α/Λ·g (sampled)].
    g_filter: Vector2<f64>,
    wm_f: Matrix3<f64>,
    nominal: MatchingParameters,
    guard_max_mm: f64,
    guard_fallback: GuardFallback,
    guard_trips: u64,
    fallback_active: bool,
}

impl MracRd3 {
    /// Builds the law for sample period `dt_s`.
    ///
    /// # Panics
    /// If the configuration or `dt_s` is invalid; use [`MracRd3::try_new`] (or validate first)
    /// where that can happen.
    pub fn new(cfg: &MracRd3Config, dt_s: f64) -> MracRd3 {
        match MracRd3::try_new(cfg, dt_s) {
            Ok(law) => law,
            Err(e) => panic!("MracRd3::new: {e}"),
        }
    }

    /// Validates `cfg` and `dt_s`, then designs every discrete filter.
    pub fn try_new(cfg: &MracRd3Config, dt_s: f64) -> Result<MracRd3, MracConfigError> {
        cfg.validate()?;
        check_period(dt_s)?;
        let pf = cfg.filter_pole;
        let [l0, l1] = poly_from_real_poles([pf, pf]);
        let inv_lambda = zoh(&Matrix2::new(0.0, 1.0, -l0, -l1), &Vector2::new(0.0, 1.0), dt_s)?;
        let mut theta_initial = initial_theta::<THETA_LEN>(&cfg.theta_initial, cfg.theta_initial_len);
        if cfg.adaptation_law == AdaptationLaw::LeastSquares {
            theta_initial[0] = theta_initial[0].clamp(cfg.least_squares.c0_min, cfg.least_squares.c0_max);
        }
        let nominal = match cfg.nominal {
            Some(m) => m,
            None => rd3_matching_parameters(PAPER_KP, PAPER_DEN, cfg)?,
        };
        let t = nominal.theta;
        // Friction parameters [Fc, −Fc·θ1] scaled for Fc of a few tenths of a volt.
        let fc_scale = 0.3;
        let scale = [t[0], t[1], t[2], t[3], t[4], t[5], fc_scale, fc_scale * t[1], fc_scale * t[2]];
        let active = if cfg.friction_regressor { LS_LEN } else { THETA_LEN };
        // Directions the reference does not excite relax to θ* of the nominal model and to a
        // Coulomb amplitude of fc_scale (the middle of what the friction regressor expects).
        let anchor = [t[0], t[1], t[2], t[3], t[4], t[5], fc_scale, -fc_scale * t[1], -fc_scale * t[2]];
        let w = super::least_squares::FRICTION_PRIOR_WEIGHT;
        let prior_weight = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, w, w, w];
        Ok(MracRd3 {
            dt_s,
            filter_pole: pf,
            gains: Vector6::from(cfg.adaptation_gains),
            rho_gain: cfg.rho_gain,
            leakage: cfg.leakage,
            theta_norm_max: cfg.theta_norm_max,
            adaptation_enabled: cfg.adaptation_enabled,
            theta_initial,
            warm_started: cfg.theta_initial[..cfg.theta_initial_len].iter().any(|v| *v != 0.0),
            rho_initial: cfg.rho_initial,
            wm: unity_dc_lowpass(cfg.wm_denominator(), dt_s)?,
            model_state: Vector3::zeros(),
            wm_bank: SMatrix::zeros(),
            inv_lambda,
            u_filter: Vector2::zeros(),
            y_filter: Vector2::zeros(),
            theta: Vector6::from(theta_initial),
            rho: cfg.rho_initial,
            derivatives: DerivativeFilter::new(dt_s)?,
            omega: Vector6::zeros(),
            phi: Vector6::zeros(),
            xi: 0.0,
            epsilon: 0.0,
            e0_mm: 0.0,
            y_mm: 0.0,
            r_mm: 0.0,
            sample_valid: false,
            last_applied_v: 0.0,
            primed: false,
            pending_align: None,
            configured_law: cfg.adaptation_law,
            law: cfg.adaptation_law,
            friction_regressor: cfg.friction_regressor,
            ls: LeastSquares::new(&cfg.least_squares, &scale, &anchor, &prior_weight, dt_s, active),
            theta_f: Vector3::zeros(),
            omega_f: Vector3::zeros(),
            g_filter: Vector2::zeros(),
            wm_f: Matrix3::zeros(),
            nominal,
            guard_max_mm: cfg.guard_model_error_max_mm,
            guard_fallback: cfg.guard_fallback,
            guard_trips: 0,
            fallback_active: false,
        })
    }

    /// The adaptation law running now (the gradient law after a guard fallback to it).
    pub fn adaptation_law(&self) -> AdaptationLaw {
        self.law
    }

    /// Times the divergence guard tripped since the law was built.
    pub fn guard_trips(&self) -> u64 {
        self.guard_trips
    }

    /// Whether the law runs on the guard's fallback (until reconfigured or reset).
    pub fn fallback_active(&self) -> bool {
        self.fallback_active
    }

    /// Friction parameters [Fc, −Fc·θ1] of the least-squares law.
    pub fn friction_theta(&self) -> &[f64] {
        self.theta_f.as_slice()
    }

    /// Least squares' last prediction error z − θᵀψ [V].
    pub fn prediction_error_v(&self) -> f64 {
        self.ls.prediction_error_v()
    }

    fn uses_friction_terms(&self) -> bool {
        self.friction_regressor && self.law == AdaptationLaw::LeastSquares
    }

    /// The divergence guard: back to θ* (and, if so configured, to the gradient law), the
    /// reference model onto the plant so the error restarts from 0.
    fn trip_guard(&mut self, y_mm: f64) {
        self.guard_trips += 1;
        self.fallback_active = true;
        self.restart_estimate(self.nominal.theta, self.nominal.rho, true);
        if self.guard_fallback == GuardFallback::Gradient {
            self.law = AdaptationLaw::Gradient;
        }
        let (v, a) = (self.derivatives.velocity_mm_s(), self.derivatives.acceleration_mm_s2());
        self.align_model(y_mm, v, a);
        self.e0_mm = 0.0;
    }

    /// θ = [c0, θ1(2), θ3, θ2(2)].
    pub fn theta(&self) -> &[f64] {
        self.theta.as_slice()
    }

    /// Estimate ρ of the high-frequency-gain ratio kp/km.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// `false` freezes θ and ρ where they are; `true` resumes adaptation.
    pub fn set_adaptation(&mut self, enabled: bool) {
        self.adaptation_enabled = enabled;
    }

    /// θ and ρ back to their initial values (filters and reference model untouched).
    pub fn reset_adaptation(&mut self) {
        self.restart_estimate(self.theta_initial, self.rho_initial, self.warm_started);
        self.law = self.configured_law;
        self.fallback_active = false;
    }

    /// θ, ρ onto a starting point, the friction terms at 0 and least squares' covariance at
    /// P(0), or at P(0)/MOTION_RESTART_CONFIDENCE where a law that has run restarts at a
    /// model-based point (θ* or a given θ(0), not θ(0) = 0): the axis is moving then.
    fn restart_estimate(&mut self, theta: [f64; THETA_LEN], rho: f64, model_based: bool) {
        self.theta = Vector6::from(theta);
        self.rho = rho;
        self.theta_f = Vector3::zeros();
        let in_motion = self.primed && model_based;
        self.ls.restart_covariance(if in_motion { MOTION_RESTART_CONFIDENCE } else { 1.0 });
    }

    /// Reference-model output ym = Wm·r [mm] at the last `update`.
    pub fn reference_model_output_mm(&self) -> f64 {
        self.model_state[0]
    }

    /// Reference-model velocity ẏm [mm/s] and acceleration ÿm [mm/s²] at the last `update`.
    pub fn reference_model_motion_mm(&self) -> (f64, f64) {
        (self.model_state[1], self.model_state[2])
    }

    /// Whether the law compensates Coulomb friction itself (least squares with the friction
    /// regressor): the supervisor's friction compensation then stays out of its way.
    pub fn compensates_friction(&self) -> bool {
        self.uses_friction_terms()
    }

    /// Model error e0 = y − ym [mm] of the last `update`.
    pub fn model_error_mm(&self) -> f64 {
        self.e0_mm
    }

    /// `[pf·ż, pf²·z]` of a 1/Λ filter state: the regressor components α(s)/Λ(s)·x.
    fn alpha_over_lambda(&self, state: &Vector2<f64>) -> (f64, f64) {
        (self.filter_pole * state[1], self.filter_pole * self.filter_pole * state[0])
    }

    /// One Euler step of θ̇ = Γ(ε·φ − σθ), ρ̇ = γ(ε·ξ − σρ) (sgn kp = +1), then the projection.
    fn adapt(&mut self) {
        if self.law == AdaptationLaw::LeastSquares {
            self.adapt_least_squares();
            return;
        }
        let theta_dot = (self.phi * self.epsilon - self.theta * self.leakage).component_mul(&self.gains);
        self.theta += theta_dot * self.dt_s;
        self.rho += self.rho_gain * (self.epsilon * self.xi - self.leakage * self.rho) * self.dt_s;
        project_onto_ball(self.theta.as_mut_slice(), self.theta_norm_max);
        self.rho = self.rho.clamp(-self.theta_norm_max, self.theta_norm_max);
    }

    /// One RLS step on `Wm·u = θᵀψ` (+ the Coulomb terms), all signals of this sample.
    fn adapt_least_squares(&mut self) {
        let bank = self.wm_bank.row(0);
        let z = bank[WM_BANK_SAMPLED];
        let f = self.wm_f.row(0);
        let psi = SVector::<f64, LS_LEN>::from([self.y_mm, bank[0], bank[1], bank[2], bank[3], bank[4], f[0], f[1], f[2]]);
        let mut theta = SVector::<f64, LS_LEN>::from([
            self.theta[0], self.theta[1], self.theta[2], self.theta[3], self.theta[4], self.theta[5],
            self.theta_f[0], self.theta_f[1], self.theta_f[2],
        ]);
        self.ls.update(&mut theta, z, &psi);
        project_onto_ball(&mut theta.as_mut_slice()[..THETA_LEN], self.theta_norm_max);
        self.theta = theta.fixed_rows::<THETA_LEN>(0).into_owned();
        self.theta_f = theta.fixed_rows::<3>(THETA_LEN).into_owned();
        // ρ has no role in this law; report the one its c0 implies (ρ* = 1/c0*).
        self.rho = 1.0 / self.theta[0];
    }
}

impl ControlLaw for MracRd3 {
    /// Advances the y-filter, the reference model and the sampled part of the Wm bank to this
    /// sample (sampled signals ramp from their previous values, see `zoh`), then `u = θᵀω`,
    /// `ω = [r, ω1, y, ω2]`, and the normalised estimation error ε of this sample. A non-finite
    /// input skips the sample: the last applied command is returned and nothing adapts or
    /// integrates.
    fn update(&mut self, y_mm: f64, r: &ReferenceMm) -> LawOutput {
        self.sample_valid = y_mm.is_finite() && r.position.is_finite();
        if !self.sample_valid {
            return self.output(self.last_applied_v);
        }
        let pending_align = self.pending_align.take();
        if let (Some((v, a, u)), false) = (pending_align, self.primed) {
            self.init_filters(y_mm, v, a, u);
        }
        if self.primed {
            self.y_filter = self.inv_lambda.step_ramp(&self.y_filter, self.y_mm, y_mm);
            self.model_state = self.wm.step_ramp(&self.model_state, self.r_mm, r.position);
            self.derivatives.step(self.y_mm, y_mm);
        }
        let (w1a, w1b) = self.alpha_over_lambda(&self.u_filter);
        let (w2a, w2b) = self.alpha_over_lambda(&self.y_filter);
        let omega = Vector6::new(r.position, w1a, w1b, y_mm, w2a, w2b);
        if self.primed {
            let then = self.omega.fixed_rows::<WM_BANK_SAMPLED>(1).transpose();
            let now = omega.fixed_rows::<WM_BANK_SAMPLED>(1).transpose();
            let mut sampled = self.wm_bank.fixed_columns_mut::<WM_BANK_SAMPLED>(0);
            let next = self.wm.ad * &sampled + self.wm.bd * then + self.wm.slope * (now - then);
            sampled.copy_from(&next);
        }
        self.omega = omega;
        self.y_mm = y_mm;
        self.r_mm = r.position;
        if let Some((v, a, _)) = pending_align {
            self.align_model(y_mm, v, a);
        }
        if self.friction_regressor {
            // g is the hard sign of the reference-model velocity (a smoothed sign diverged).
            let g = motion_sign(self.model_state[1], self.model_state[2]);
            let (fa, fb) = self.alpha_over_lambda(&self.g_filter);
            if self.primed {
                for (col, now) in [(1, fa), (2, fb)] {
                    let then = self.omega_f[col];
                    let x = self.wm_f.column(col).into_owned();
                    self.wm_f.set_column(col, &self.wm.step_ramp(&x, then, now));
                }
            }
            self.omega_f = Vector3::new(g, fa, fb);
        }
        let ym = self.model_state[0];
        self.e0_mm = y_mm - ym;
        if self.configured_law == AdaptationLaw::LeastSquares
            && self.guard_max_mm > 0.0
            && (!(self.e0_mm.abs() <= self.guard_max_mm) || !self.theta.iter().all(|v| v.is_finite()))
        {
            self.trip_guard(y_mm);
        }
        // φ = −Wm·ω: its r-component is −ym.
        let bank = self.wm_bank.row(0);
        self.phi = -Vector6::new(ym, bank[0], bank[1], bank[2], bank[3], bank[4]);
        let uf = bank[WM_BANK_SAMPLED];
        self.xi = self.theta.dot(&self.phi) + uf;
        let m2 = 1.0 + self.phi.norm_squared() + uf * uf;
        self.epsilon = (self.e0_mm - self.rho * self.xi) / m2;
        let friction = if self.uses_friction_terms() { self.theta_f.dot(&self.omega_f) } else { 0.0 };
        self.output(self.theta.dot(&omega) + friction)
    }

    /// Adapts (unless frozen or saturated) and advances the u-filter and uf with the applied
    /// command.
    fn applied(&mut self, u_applied_v: f64, saturated: bool) {
        if !self.sample_valid || !u_applied_v.is_finite() {
            return;
        }
        // Least squares' input-error model holds for the applied command, saturated or not.
        if self.adaptation_enabled && (!saturated || self.law == AdaptationLaw::LeastSquares) {
            self.adapt();
        }
        if self.friction_regressor {
            let g = self.omega_f[0];
            self.g_filter = self.inv_lambda.step_held(&self.g_filter, g);
            let x = self.wm_f.column(0).into_owned();
            self.wm_f.set_column(0, &self.wm.step_held(&x, g));
        }
        self.u_filter = self.inv_lambda.step_held(&self.u_filter, u_applied_v);
        let mut uf = self.wm_bank.column_mut(WM_BANK_SAMPLED);
        let next = self.wm.step_held(&uf.clone_owned(), u_applied_v);
        uf.copy_from(&next);
        self.last_applied_v = u_applied_v;
        self.sample_valid = false;
        self.primed = true;
    }

    /// Reference model onto the plant (ym = y, ẏm = v, ÿm = a); the u-filter onto its steady
    /// state for the present u, the y-filter onto a ramp through (y, v); the Wm bank onto its
    /// steady state for the resulting regressor, so e0 = 0 and ε ≈ 0 at the switch.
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

impl MracRd3 {
    /// A re-configured law (another adaptation law, its settings, the guard) takes over the
    /// regressor filters, the reference model and the friction regressor's filters of `old`
    /// when both use the same filters (rate, Λ, Wm): they describe the plant's true history,
    /// where `align` could only guess a steady state (with friction, a least-squares law started
    /// on guessed filters and P(0) took a 30 mm transient from a running gradient law). The
    /// estimate carries over too where the law would learn the same thing (same adaptation law,
    /// friction regressor, θ(0) and nominal model: a re-tuned gain, forgetting, dead zone or
    /// guard); otherwise θ starts from `mrac.theta_initial`. Returns whether the filters carried
    /// over.
    pub fn carry_over(&mut self, old: &MracRd3) -> bool {
        let same_filters = self.dt_s == old.dt_s && self.filter_pole == old.filter_pole && self.wm == old.wm;
        if !same_filters || !old.primed {
            return false;
        }
        self.model_state = old.model_state;
        self.wm_bank = old.wm_bank;
        self.u_filter = old.u_filter;
        self.y_filter = old.y_filter;
        self.derivatives = old.derivatives;
        self.omega = old.omega;
        self.e0_mm = old.e0_mm;
        self.y_mm = old.y_mm;
        self.r_mm = old.r_mm;
        self.sample_valid = old.sample_valid;
        self.last_applied_v = old.last_applied_v;
        self.primed = old.primed;
        self.pending_align = old.pending_align;
        self.g_filter = old.g_filter;
        self.wm_f = old.wm_f;
        self.omega_f = old.omega_f;
        if !(self.friction_regressor && old.friction_regressor) {
            // The friction filters of a law without the regressor never ran.
            self.g_filter = Vector2::zeros();
            self.wm_f = Matrix3::zeros();
            self.omega_f = Vector3::zeros();
        }
        let same_estimate = self.configured_law == old.configured_law
            && self.friction_regressor == old.friction_regressor
            && self.theta_initial == old.theta_initial
            && self.nominal == old.nominal;
        if same_estimate && self.ls.carry_information(&old.ls) {
            // Restarting it dropped the learnt friction terms (3.5 V of Wm·u at once), and the
            // command rang by ±13 V on a re-tuned dead zone.
            (self.theta, self.rho, self.theta_f) = (old.theta, old.rho, old.theta_f);
            self.guard_trips = old.guard_trips;
        } else {
            // It starts from θ(0) with the axis moving.
            self.restart_estimate(self.theta_initial, self.rho_initial, self.warm_started);
        }
        true
    }

    /// Least squares taking over the axis again after another law ran: its estimate is stale
    /// (it did not adapt meanwhile, and its covariance still claims the confidence of then), so a
    /// warm-started law restarts from θ(0) = θ* (trusted, see `restart_estimate`); a law
    /// started from θ(0) = 0 keeps its estimate (better than none).
    pub fn restart_stale_estimate(&mut self) {
        if self.configured_law == AdaptationLaw::LeastSquares && self.warm_started {
            let (trips, fallback) = (self.guard_trips, self.fallback_active);
            self.reset_adaptation();
            self.guard_trips = trips;
            self.fallback_active = fallback;
        }
    }

    /// Reference model onto the plant: ym = y, ẏm = v, ÿm = a.
    fn align_model(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64) {
        self.model_state = Vector3::new(y_mm, velocity_mm_s, acceleration_mm_s2);
    }

    /// Filters of a law that has not been running onto their steady states: the u-filter for
    /// a constant u, the y-filter for y moving with (v, a), the Wm bank for the resulting
    /// regressor (a law fed every sample keeps its own: they describe the plant's true history).
    fn init_filters(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, u_v: f64) {
        let pf = self.filter_pole;
        self.u_filter = Vector2::new(u_v / (pf * pf), 0.0);
        // 1/(s+pf)² = Σ (−1)^k (k+1) s^k / pf^(k+2) applied to y, ẏ, ÿ.
        let (v, a) = (velocity_mm_s, acceleration_mm_s2);
        self.y_filter = Vector2::new(
            y_mm / pf.powi(2) - 2.0 * v / pf.powi(3) + 3.0 * a / pf.powi(4),
            v / pf.powi(2) - 2.0 * a / pf.powi(3),
        );
        let (w1a, w1b) = self.alpha_over_lambda(&self.u_filter);
        let (w2a, w2b) = self.alpha_over_lambda(&self.y_filter);
        // The reference is not known here; y stands in for it.
        self.omega = Vector6::new(y_mm, w1a, w1b, y_mm, w2a, w2b);
        self.wm_bank = SMatrix::zeros();
        for i in 0..WM_BANK_SAMPLED {
            self.wm_bank[(0, i)] = self.omega[i + 1];
        }
        self.wm_bank[(0, WM_BANK_SAMPLED)] = u_v;
        self.g_filter = Vector2::zeros();
        self.wm_f = Matrix3::zeros();
        self.omega_f = Vector3::zeros();
        self.derivatives.align(y_mm, velocity_mm_s, acceleration_mm_s2);
        self.y_mm = y_mm;
        self.r_mm = y_mm;
    }
}

impl MracRd3 {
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
    use crate::law::mrac::test_plant::{assert_model_error_converges, assert_tracks_as_its_model, run_sine, run_with_disturbance, Friction};

    use crate::law::mrac::test_plant::PLANT;

    const KP: f64 = PLANT.gain;
    fn plant_den() -> [f64; 3] {
        PLANT.position_denominator()
    }

    #[test]
    fn matching_parameters_from_the_matching_equation() {
        let m = rd3_matching_parameters(KP, plant_den(), &MracRd3Config::default()).unwrap();
        let errata = [15.509, -5.109, -16.557, -70.732, 106.624, 55.222];
        for (got, want) in m.theta.iter().zip(errata) {
            // the errata prints 3 decimals
            assert!((got - want).abs() <= 1e-3, "θ* = {:?}", m.theta);
        }
        assert!((m.rho - 0.06448).abs() < 5e-6, "ρ* = {}", m.rho);
        // rho_initial's default is half of ρ*.
        assert!((MracRd3Config::default().rho_initial - m.rho / 2.0).abs() < 1e-5);
    }

    #[test]
    fn matching_parameters_make_the_loop_equal_the_model() {
        // Independent check of θ*: closed-loop transfer c0·Λ·kp / ((Λ − θ1ᵀα)Rp − kp(θ2ᵀα + θ3Λ))
        // evaluated at several s equals Wm(s).
        use nalgebra::Complex;
        let cfg = MracRd3Config::default();
        let m = rd3_matching_parameters(KP, plant_den(), &cfg).unwrap();
        let t = m.theta;
        let pf = cfg.filter_pole;
        for w in [0.5, 12.566, 100.0, 1000.0, 5000.0] {
            let s = Complex::new(0.3, w);
            let lam = (s + pf) * (s + pf);
            let rp = s * s * s + s * s * plant_den()[2] + s * plant_den()[1] + plant_den()[0];
            let a1 = s * (t[1] * pf) + t[2] * pf * pf;
            let a2 = s * (t[4] * pf) + t[5] * pf * pf;
            let closed = lam * (t[0] * KP) / ((lam - a1) * rp - (a2 + lam * t[3]) * KP);
            let d = cfg.wm_denominator();
            let wm = Complex::new(cfg.km(), 0.0) / (s * s * s + s * s * d[2] + s * d[1] + d[0]);
            assert!((closed - wm).norm() < 1e-9 * wm.norm().max(1.0), "ω = {w}: {closed} vs {wm}");
        }
    }

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert!(MracRd3Config::default().validate().is_ok());
        let bad = MracRd3Config { adaptation_gains: [0.2, -1.0, 20.0, 0.2, 0.2, 0.2], ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("mrac.rd3.adaptation_gains"));
        let bad = MracRd3Config { theta_initial_len: 4, ..Default::default() };
        assert!(matches!(bad.validate(), Err(MracConfigError::ThetaInitialLength { expected: 6, .. })));
        let bad = MracRd3Config { theta_norm_max: 10.0, theta_initial: [100.0; 6], theta_initial_len: 6, ..Default::default() };
        assert!(matches!(bad.validate(), Err(MracConfigError::ThetaInitialOutsideBound { .. })));
        assert!(MracRd3::try_new(&Default::default(), f64::NAN).is_err());
    }

    #[test]
    fn freeze_and_reset() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let r = ReferenceMm { position: 5.0, ..Default::default() };
        law.set_adaptation(false);
        for _ in 0..200 {
            let u = law.update(0.0, &r).command_v;
            law.applied(u, false);
        }
        assert_eq!(law.theta(), &[0.0; 6]);
        assert_eq!(law.rho(), 0.03224);
        law.set_adaptation(true);
        for _ in 0..200 {
            let u = law.update(0.0, &r).command_v;
            law.applied(u, false);
        }
        assert_ne!(law.theta(), &[0.0; 6]);
        law.reset_adaptation();
        assert_eq!(law.theta(), &[0.0; 6]);
        assert_eq!(law.rho(), 0.03224);
    }

    #[test]
    fn saturated_samples_do_not_adapt() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let r = ReferenceMm { position: 50.0, ..Default::default() };
        for _ in 0..1000 {
            let u = law.update(0.0, &r).command_v;
            law.applied(10.0, true);
            assert!(u.is_finite());
        }
        assert_eq!(law.theta(), &[0.0; 6]);
    }

    #[test]
    fn align_zeroes_the_model_error() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        law.align(-3.0, 40.0, 200.0, 0.7);
        let out = law.update(-3.0, &ReferenceMm { position: -3.0, ..Default::default() });
        assert_eq!(out.reference_model_mm, -3.0);
        assert_eq!(law.model_error_mm(), 0.0);
        assert!((out.velocity_mm_s - 40.0).abs() < 1e-12);
    }

    #[test]
    fn align_between_samples_zeroes_the_model_error_at_the_next_one() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        law.align(-3.0, 40.0, 200.0, 0.7);
        let y_next = -3.0 + 40.0 * 1e-3;
        let out = law.update(y_next, &ReferenceMm { position: -2.0, ..Default::default() });
        assert_eq!(out.reference_model_mm, y_next);
        assert_eq!(law.model_error_mm(), 0.0);
    }

    #[test]
    fn bumpless_switch_in_closed_loop() {
        let m = rd3_matching_parameters(KP, plant_den(), &MracRd3Config::default()).unwrap();
        let mut cfg = MracRd3Config { adaptation_enabled: false, rho_initial: m.rho, ..Default::default() };
        cfg.theta_initial = m.theta;
        cfg.theta_initial_len = 6;
        let mut law = MracRd3::new(&cfg, 1e-3);
        let s = crate::law::mrac::test_plant::run_switch(&mut law, 1.0);
        println!("rd3 (θ*) switch: {s:?}");
        assert_eq!(s.model_error_at_switch_mm, 0.0);
        // After the switch ym runs from y towards r at the model's speed: e0 is bounded by the
        // gap the P law left, and the law (whose filters ran all along) then follows the model.
        assert!(s.model_error_peak_mm < 1.2 * s.tracking_error_at_switch_mm, "{s:?}");
        assert!(s.model_error_peak_last_200ms_mm < 0.05, "{s:?}");
    }

    #[test]
    fn at_theta_star_the_loop_is_the_model_without_adapting() {
        let m = rd3_matching_parameters(KP, plant_den(), &MracRd3Config::default()).unwrap();
        let mut cfg = MracRd3Config { adaptation_enabled: false, rho_initial: m.rho, ..Default::default() };
        cfg.theta_initial = m.theta;
        cfg.theta_initial_len = 6;
        let mut law = MracRd3::new(&cfg, 1e-3);
        let run = run_sine(&mut law, 4.0, Friction::Off, |l| l.theta().to_vec());
        println!("rd3 at θ*, frozen: {run}");
        // Exactly matched in continuous time; the sampled loop at 1 kHz stays within 5 µm.
        assert!(run.model_error_peak_last_2s_mm < 0.005, "{run}");
    }

    #[test]
    fn sine_without_friction_follows_the_model() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let run = run_sine(&mut law, 20.0, Friction::Off, |l| l.theta().to_vec());
        println!("rd3, no friction: {run}, ρ = {:.5}", law.rho());
        assert!(run.model_error_peak_last_2s_mm <= 0.01, "{run}");
        // Any law that follows Wm(s) has |r − y| = 50·|1 − Wm(j4π)| at 2 Hz (errata: 4.087 mm).
        let expected_mm = assert_tracks_as_its_model(&run, |w| MracRd3Config::default().reference_model_response(w));
        assert!((expected_mm - 4.087).abs() < 5e-4, "{expected_mm}");
        assert!(run.theta_norm_max < DEFAULT_THETA_NORM_MAX / 2.0, "projection would bind: {run}");
        assert_model_error_converges(&run);
        // Regression value, not an independent figure: this implementation's |e0| falls below
        // 0.1 mm for good at 2.73 s on this plant (the README's table, through feed_sim, agrees).
        assert!((2.72..2.74).contains(&run.last_model_error_above_s[0]), "{run}");
    }

    #[test]
    fn sine_with_friction_stays_bounded() {
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let run = run_sine(&mut law, 60.0, Friction::Paper, |l| l.theta().to_vec());
        println!("rd3, friction: {run}, ρ = {:.5}", law.rho());
        assert!(run.model_error_peak_last_2s_mm < 5.0, "{run}");
        assert!(run.theta_norm_max < DEFAULT_THETA_NORM_MAX, "{run}");
    }

    #[test]
    fn large_disturbance_keeps_theta_bounded() {
        // ±8 V square-wave disturbance with friction for 30 s, Γ ten times the default, and a
        // radius below the ‖θ‖ ≈ 0.83 the law settles on undisturbed, so the projection must act.
        let radius = 0.5;
        let gains = MracRd3Config::default().adaptation_gains.map(|g| 10.0 * g);
        let cfg = MracRd3Config { theta_norm_max: radius, adaptation_gains: gains, ..Default::default() };
        let mut law = MracRd3::new(&cfg, 1e-3);
        let worst = run_with_disturbance(&mut law, 30.0, 8.0, |l| l.theta().to_vec());
        println!("rd3, disturbance: max ‖θ‖ = {worst}, ρ = {}", law.rho());
        assert!(worst <= radius + 1e-12, "{worst}");
        assert!(worst > 0.99 * radius, "the projection never acted: {worst}");
        assert!(law.rho().abs() <= radius);
    }

    #[test]
    fn on_feed_plant_sim_follows_the_model_and_stays_bounded_with_friction() {
        use crate::law::mrac::test_plant::{feed_plant_sim, run_sine_on};
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let run = run_sine_on(&mut feed_plant_sim(Friction::Off), &mut law, 20.0, |l| l.theta().to_vec());
        println!("rd3 on feed_plant_sim, no friction: {run}");
        assert!(run.model_error_peak_last_2s_mm <= 0.01, "{run}");
        let mut law = MracRd3::new(&MracRd3Config::default(), 1e-3);
        let run = run_sine_on(&mut feed_plant_sim(Friction::Paper), &mut law, 60.0, |l| l.theta().to_vec());
        println!("rd3 on feed_plant_sim, friction: {run}");
        assert!(run.model_error_peak_last_2s_mm < 5.0 && run.theta_norm_max < DEFAULT_THETA_NORM_MAX, "{run}");
    }
}
