//! Recursive least squares for the direct input-error model of the relative-degree-3 MRAC
//! (`mrac.adaptation_law = least_squares`), the paper's "direct input error + least squares".
//!
//! With `u` the plant's input and θ* the matching parameters, the matching equation says
//! `c0*·Wm⁻¹·y = u − θ1*ᵀω1 − θ3*·y − θ2*ᵀω2`; filtered by Wm it is linear in all six parameters:
//! `z = Wm·u = θ*ᵀψ`, `ψ = [y, Wm·ω1, Wm·y, Wm·ω2]` — no ρ and no sign of kp needed. Coulomb
//! friction `Fc·g` at the input adds `Fc·Wm·g − Fc·θ1ᵀ·Wm·(α/Λ)·g`: three more regressors with
//! parameters `[Fc, −Fc·θ1]` (`mrac.friction_regressor`).
//!
//! What made it work in the team's simulation (`beyond-the-paper.md`), all here:
//! parameter-scaled coordinates (θ = S·η, S = |θ*| of the nominal model, so P(0) = I means "each
//! parameter known to its own order of magnitude"), forgetting 0.995 per ms (towards the prior,
//! see [`LeastSquares`]), trace(P) bounded, a
//! dead zone on the prediction error (1 µm quantisation), projection of c0 onto [c0_min, c0_max]
//! (from θ(0) = 0, c0 > 0 is what makes the command non-zero), and almost no normalisation
//! (m² = 1 + |ψη|²/10⁹): strong normalisation lets the first µm-level samples dominate.

use nalgebra::{SMatrix, SVector};

/// Number of parameters: six of the controller, three of the Coulomb terms.
pub const LS_LEN: usize = 9;

/// Prior information of the Coulomb terms relative to the controller's (see [`LeastSquares`]).
pub const FRICTION_PRIOR_WEIGHT: f64 = 0.1;

/// Normalisation scale of m² = 1 + |ψη|²/NORMALISATION.
const NORMALISATION: f64 = 1e9;

/// Settings (parameter names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeastSquaresConfig {
    /// [mrac.ls.forgetting_per_ms], rescaled to the sample period.
    pub forgetting_per_ms: f64,
    /// [mrac.ls.trace_max] bound on trace(P) (scaled coordinates).
    pub trace_max: f64,
    /// [mrac.ls.dead_zone_v].
    pub dead_zone_v: f64,
    /// [mrac.ls.c0_min], [mrac.ls.c0_max].
    pub c0_min: f64,
    pub c0_max: f64,
}

impl Default for LeastSquaresConfig {
    fn default() -> Self {
        LeastSquaresConfig { forgetting_per_ms: 0.995, trace_max: 6.0, dead_zone_v: 0.02, c0_min: 2.0, c0_max: 100.0 }
    }
}

/// The estimator, in information form: R = P⁻¹ in scaled coordinates, the anchor η0 its
/// forgetting decays towards, the scales, the forgetting per sample.
///
/// Why forgetting towards a prior, not plain exponential forgetting: the paper's sine excites
/// only two of the six controller directions. Plain forgetting lets the information in the
/// other four decay to nothing, P grows there up to its trace bound, and every sample's
/// unmodelled remainder (Stribeck, a stuck sample at a reversal, quantisation) walks θ along them
/// while e0 stays small: θ drifted from θ* to a third of it within a few seconds with friction ×2,
/// until the loop lost stability at frequencies the sine does not show and the guard had to act.
/// Here the forgotten information is replaced by the prior's (R ← λR + (1 − λ)R0 + ψψᵀ/m²),
/// which is the exact recursive solution of least squares regularised towards η0 with weight
/// (1 − λ)·R0 per sample: excited directions follow the data as before (R ≫ R0 there),
/// unexcited ones relax to the anchor within the forgetting memory, and P ≤ R0⁻¹ always, so the
/// trace bound holds by construction. The Coulomb terms get a tenth of that prior: every
/// reversal excites them and their true values vary with the axis (×0.5…×2 here). On the
/// paper's sine, e0 at friction ×1 / ×2 / none: full weight 0.036 / 0.048 / 0.023 mm, a tenth
/// 0.026 / 0.033 / 0.005 mm; a hundredth 0.013 / 0.014 / 0.004 mm but from θ(0) = 0 on the
/// ×1.3 plant with friction ×2 the guard then acts in more runs and the start-up on ×0.7 breaks
/// 5 mm.
#[derive(Clone, Copy, Debug)]
pub struct LeastSquares {
    r: SMatrix<f64, LS_LEN, LS_LEN>,
    /// Prior information R0 = diag(r0) on the active parameters.
    r0: SVector<f64, LS_LEN>,
    /// Anchor in scaled coordinates.
    anchor: SVector<f64, LS_LEN>,
    scale: SVector<f64, LS_LEN>,
    forgetting: f64,
    config: LeastSquaresConfig,
    /// How many parameters are estimated (6, or more with the friction regressor).
    active: usize,
    /// Last prediction error z − θᵀψ [V].
    prediction_error_v: f64,
}

impl LeastSquares {
    /// `anchor` (unscaled) is where the unexcited directions relax to (θ* of the nominal model);
    /// `prior_weight` scales each parameter's prior information (1 for the controller's).
    pub fn new(
        config: &LeastSquaresConfig,
        scale: &[f64; LS_LEN],
        anchor: &[f64; LS_LEN],
        prior_weight: &[f64; LS_LEN],
        dt_s: f64,
        active: usize,
    ) -> LeastSquares {
        let active = active.min(LS_LEN);
        let scale = SVector::from_fn(|i, _| scale[i].abs().max(1e-6));
        let mut ls = LeastSquares {
            r: SMatrix::identity(),
            // R0 = I (P(0) = I), or more where trace_max asks for less, times the weights.
            r0: SVector::from_fn(|i, _| (active as f64 / config.trace_max).max(1.0) * prior_weight[i]),
            anchor: SVector::from_fn(|i, _| if i < active { anchor[i] / scale[i] } else { 0.0 }),
            scale,
            forgetting: config.forgetting_per_ms.powf(dt_s / 1e-3),
            config: *config,
            active,
            prediction_error_v: 0.0,
        };
        ls.restart_covariance(1.0);
        ls
    }

    /// R back to `confidence`·R0 on the active parameters (P = P(0)/confidence; inactive ones
    /// have R = I and no update, so they never move).
    pub fn restart_covariance(&mut self, confidence: f64) {
        self.r = SMatrix::identity();
        for i in 0..self.active {
            self.r[(i, i)] = confidence * self.r0[i];
        }
    }

    /// Takes over `old`'s information R where it is in the same coordinates (the same
    /// parameters, scaled alike); returns whether it did.
    pub fn carry_information(&mut self, old: &LeastSquares) -> bool {
        let same = self.active == old.active && self.scale == old.scale;
        if same {
            self.r = old.r;
        }
        same
    }

    pub fn prediction_error_v(&self) -> f64 {
        self.prediction_error_v
    }

    /// trace(P) in scaled coordinates (of the controller's six, ≤ trace_max by construction).
    pub fn trace(&self) -> f64 {
        self.r.fixed_view::<LS_LEN, LS_LEN>(0, 0).cholesky().map_or(f64::NAN, |c| {
            let p = c.inverse();
            (0..self.active).map(|i| p[(i, i)]).sum()
        })
    }

    /// Projection onto the admissible set: c0 ∈ [c0_min, c0_max].
    pub fn project(&self, theta: &mut SVector<f64, LS_LEN>) {
        theta[0] = theta[0].clamp(self.config.c0_min, self.config.c0_max);
    }

    /// One update with measurement `z` = Wm·u and regressor `psi` (unscaled):
    /// R ← λR + (1 − λ)R0 (+ ψψᵀ/m² outside the dead zone),
    /// η ← η + R⁻¹·[(1 − λ)R0·(η0 − η) (+ ψ·e/m²)].
    pub fn update(&mut self, theta: &mut SVector<f64, LS_LEN>, z: f64, psi: &SVector<f64, LS_LEN>) {
        let error = z - theta.dot(psi);
        self.prediction_error_v = error;
        let learn = error.is_finite() && error.abs() > self.config.dead_zone_v && psi.iter().all(|v| v.is_finite());
        let psi_eta = psi.component_mul(&self.scale);
        let m2 = 1.0 + psi_eta.norm_squared() / NORMALISATION;
        let eta = theta.component_div(&self.scale);
        let leak = 1.0 - self.forgetting;
        let mut r = self.r * self.forgetting;
        let mut rhs = SVector::<f64, LS_LEN>::zeros();
        for i in 0..self.active {
            r[(i, i)] += leak * self.r0[i];
            rhs[i] = leak * self.r0[i] * (self.anchor[i] - eta[i]);
        }
        if learn {
            let mut psi_active = psi_eta;
            psi_active.rows_mut(self.active, LS_LEN - self.active).fill(0.0);
            r += psi_active * psi_active.transpose() / m2;
            rhs += psi_active * (error / m2);
        }
        // Inactive parameters: R stays I there and rhs 0, so they do not move.
        for i in self.active..LS_LEN {
            r.row_mut(i).fill(0.0);
            r.column_mut(i).fill(0.0);
            r[(i, i)] = 1.0;
        }
        let Some(cholesky) = r.cholesky() else { return };
        self.r = r;
        *theta += cholesky.solve(&rhs).component_mul(&self.scale);
        self.project(theta);
    }
}
