//! The nominal plant model of Eq. 4–6, in the paper's units (mm, V, s).

use nalgebra::{Matrix3, RowVector3, Vector3};

use super::{finite, DesignError};

/// The identified speed loop `Gv(s) = gain / (s² + a1·s + a0)` (volts in, mm/s out, Eq. 4).
/// The position plant is `G(s) = Gv(s)/s` (Eq. 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantModel {
    /// Numerator `b0` [mm/s per V · 1/s²]; the DC speed gain is `gain / a0` mm/s per V.
    pub gain: f64,
    /// Damping coefficient [1/s].
    pub a1: f64,
    /// Stiffness coefficient [1/s²].
    pub a0: f64,
}

/// A single-input single-output state-space model with three states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateSpace3 {
    pub a: Matrix3<f64>,
    pub b: Vector3<f64>,
    pub c: RowVector3<f64>,
}

impl PlantModel {
    /// The paper's identified model (Eq. 4): 7021589.65 / (s² + 67.3 s + 35284.37).
    pub const PAPER: PlantModel = PlantModel { gain: 7_021_589.65, a1: 67.3, a0: 35_284.37 };

    /// Checks the coefficients: finite, and a non-zero gain (with zero gain nothing is controllable).
    pub fn new(gain: f64, a1: f64, a0: f64) -> Result<PlantModel, DesignError> {
        finite("model.gain", gain)?;
        finite("model.a1", a1)?;
        finite("model.a0", a0)?;
        if gain == 0.0 {
            return Err(DesignError::Zero { what: "model.gain" });
        }
        Ok(PlantModel { gain, a1, a0 })
    }

    /// Eq. 6: states `x = [position, velocity, acceleration]` (mm, mm/s, mm/s²), phase-variable
    /// form of `G(s)`, measured output the position.
    ///
    /// ```
    /// use feed_controller::design::PlantModel;
    /// let ss = PlantModel::PAPER.state_space();
    /// assert_eq!(ss.a[(2, 1)], -35284.37);
    /// assert_eq!(ss.b[2], 7021589.65);
    /// ```
    pub fn state_space(&self) -> StateSpace3 {
        StateSpace3 {
            a: Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -self.a0, -self.a1),
            b: Vector3::new(0.0, 0.0, self.gain),
            c: RowVector3::new(1.0, 0.0, 0.0),
        }
    }

    /// DC gain of the speed loop [mm/s per V].
    pub fn dc_speed_gain(&self) -> f64 {
        self.gain / self.a0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_space_realises_the_transfer_function() {
        // C (sI − A)^{-1} B at a test frequency must equal b0 / (s (s² + a1 s + a0)).
        let m = PlantModel::PAPER;
        let ss = m.state_space();
        for w in [1.0, 30.0, 187.8, 1000.0] {
            let s = nalgebra::Complex::new(0.0, w);
            let a = ss.a.map(|v| nalgebra::Complex::new(v, 0.0));
            let si_a = Matrix3::from_diagonal_element(s) - a;
            let x = si_a.try_inverse().unwrap() * ss.b.map(|v| nalgebra::Complex::new(v, 0.0));
            let g = x[0];
            let expected = nalgebra::Complex::new(m.gain, 0.0) / (s * (s * s + s * m.a1 + m.a0));
            assert!((g - expected).norm() < 1e-9 * expected.norm(), "w={w}: {g} vs {expected}");
        }
    }

    #[test]
    fn paper_model_has_the_errata_poles_and_dc_gain() {
        let m = PlantModel::PAPER;
        let eig = m.state_space().a.complex_eigenvalues();
        let mut found_osc = false;
        for e in eig.iter() {
            if e.im.abs() > 1.0 {
                assert!((e.re + 33.65).abs() < 1e-6 && (e.im.abs() - 184.8).abs() < 0.05, "{e}");
                found_osc = true;
            } else {
                assert!(e.norm() < 1e-9);
            }
        }
        assert!(found_osc);
        assert!((m.dc_speed_gain() - 199.0).abs() < 0.5);
    }

    #[test]
    fn bad_coefficients_are_rejected() {
        assert!(matches!(PlantModel::new(0.0, 1.0, 1.0), Err(DesignError::Zero { .. })));
        assert!(matches!(PlantModel::new(1.0, f64::NAN, 1.0), Err(DesignError::NonFinite { what: "model.a1", .. })));
        assert!(PlantModel::new(1.0, 2.0, 3.0).is_ok());
    }
}
