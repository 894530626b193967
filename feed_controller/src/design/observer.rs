//! The reduced-order state observer of Section 2.2 (Eq. 9–16).
//!
//! Only position is measured; velocity and acceleration are estimated by a second-order observer.
//! The states are reordered by `x = T·x̄` with `T⁻¹ = [D; C]` so that the measured state comes last:
//! `x̄ = [acceleration, velocity, position]`, `x̄1 = [acceleration, velocity]` (hidden), `x̄2 = y`.
//! The observer state `w = x̂1 − Ḡ·y` avoids differentiating `y` (Eq. 14):
//!
//! ```text
//! ẇ  = (Ā11 − Ḡ Ā21)·w + (B̄1 − Ḡ B̄2)·u + [Ā12 − Ḡ Ā22 + (Ā11 − Ḡ Ā21) Ḡ]·y
//! x̂1 = w + Ḡ·y,    x̂ = T·[x̂1; y]                                   (Eq. 16)
//! ```

use nalgebra::{Complex, Matrix2, Matrix3, Matrix3x2, RowVector2, Vector2, Vector3};

use super::placement::{acker, numerical_rank};
use super::{DesignError, StateSpace3};

/// The paper's `D` rows of `T⁻¹` (Section 2.2): pick acceleration, then velocity.
pub const PAPER_D: [[f64; 3]; 2] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]];

/// Everything Section 2.2 computes, for one plant and one pair of observer poles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedObserver {
    /// `x = T·x̄`.
    pub t: Matrix3<f64>,
    /// `T⁻¹ = [D; C]`.
    pub t_inv: Matrix3<f64>,
    /// The partition of `T⁻¹·A·T` and `T⁻¹·B` (Eq. 9).
    pub a11: Matrix2<f64>,
    pub a12: Vector2<f64>,
    pub a21: RowVector2<f64>,
    pub a22: f64,
    pub b1: Vector2<f64>,
    pub b2: f64,
    /// The observer gains `Ḡ = [ē1, ē2]ᵀ` (Eq. 12): `Ā11 − Ḡ·Ā21` has the observer poles.
    pub g: Vector2<f64>,
    /// Eq. 14/15: `ẇ = f·w + h_u·u + h_y·y`.
    pub f: Matrix2<f64>,
    pub h_u: Vector2<f64>,
    pub h_y: Vector2<f64>,
    /// Eq. 16: `x̂ = out_w·w + out_y·y` in the original coordinates (position, velocity, acceleration).
    pub out_w: Matrix3x2<f64>,
    pub out_y: Vector3<f64>,
}

/// Designs the reduced-order observer for `plant` (measured output `y = C·x`, one output) with
/// observer poles `poles` (two: a conjugate pair or two real ones), using the
/// paper's transformation `T⁻¹ = [D; C]`, `D` = [`PAPER_D`].
///
/// Sign convention: `eig(Ā11 − Ḡ·Ā21) = poles`. The gains come from Ackermann's formula on the
/// dual pair `(Ā11ᵀ, Ā21ᵀ)`, so any poles work, not just the paper's `(λ+200)²`.
///
/// Errors: [`DesignError::Singular`] if `[D; C]` is not invertible, [`DesignError::NotObservable`]
/// if `y` does not observe `x̄1` through `Ā21`, pole-set errors as in `acker`.
///
/// ```
/// use feed_controller::design::{observer_gains, PlantModel};
/// use nalgebra::Complex;
/// let obs = observer_gains(&PlantModel::PAPER.state_space(), &[Complex::from(-200.0); 2]).unwrap();
/// assert!((obs.g[0] + 17675.08).abs() < 1e-6 && (obs.g[1] - 332.7).abs() < 1e-9);
/// ```
pub fn observer_gains(plant: &StateSpace3, poles: &[Complex<f64>]) -> Result<ReducedObserver, DesignError> {
    let t_inv = Matrix3::from_rows(&[
        PAPER_D[0].into(),
        PAPER_D[1].into(),
        plant.c,
    ]);
    let t = t_inv.try_inverse().ok_or(DesignError::Singular { what: "transformation [D; C]" })?;
    let a_bar = t_inv * plant.a * t;
    let b_bar = t_inv * plant.b;

    let a11: Matrix2<f64> = a_bar.fixed_view::<2, 2>(0, 0).into_owned();
    let a12: Vector2<f64> = a_bar.fixed_view::<2, 1>(0, 2).into_owned();
    let a21: RowVector2<f64> = a_bar.fixed_view::<1, 2>(2, 0).into_owned();
    let a22 = a_bar[(2, 2)];
    let b1: Vector2<f64> = b_bar.fixed_view::<2, 1>(0, 0).into_owned();
    let b2 = b_bar[2];

    // Observability of x̄1 through the "measurement" Ā21·x̄1 = ẏ − Ā22 y − B̄2 u.
    let obs = Matrix2::from_rows(&[a21, a21 * a11]);
    let rank = numerical_rank(&obs);
    if rank < 2 {
        return Err(DesignError::NotObservable { rank });
    }
    let g: Vector2<f64> = acker(&a11.transpose(), &a21.transpose(), poles)
        .map_err(|e| match e {
            DesignError::NotControllable { rank } => DesignError::NotObservable { rank },
            other => other,
        })?
        .transpose();

    let f = a11 - g * a21;
    let h_u = b1 - g * b2;
    let h_y = a12 - g * a22 + f * g;

    // x̂ = T·[w + Ḡ y; y]
    let mut lift_w = Matrix3x2::<f64>::zeros();
    lift_w[(0, 0)] = 1.0;
    lift_w[(1, 1)] = 1.0;
    let lift_y = Vector3::new(g[0], g[1], 1.0);
    Ok(ReducedObserver {
        t,
        t_inv,
        a11,
        a12,
        a21,
        a22,
        b1,
        b2,
        g,
        f,
        h_u,
        h_y,
        out_w: t * lift_w,
        out_y: t * lift_y,
    })
}

impl ReducedObserver {
    /// The estimate `x̂ = [position, velocity, acceleration]` from `w` and `y` (Eq. 16).
    pub fn estimate(&self, w: &Vector2<f64>, y: f64) -> Vector3<f64> {
        self.out_w * w + self.out_y * y
    }

    /// The `w` for which the estimate equals `x` exactly (`w = x̂1 − Ḡ·y`); used to align the
    /// observer with a known state.
    pub fn w_for_state(&self, x: &Vector3<f64>) -> Vector2<f64> {
        let x_bar = self.t_inv * x;
        Vector2::new(x_bar[0], x_bar[1]) - self.g * x_bar[2]
    }
}
