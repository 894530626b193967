//! The feed axis's plant model, one definition for the controller (its nominal design model) and
//! the plant simulator (the plant it simulates): the identified speed loop of Eq. 4/5,
//! `Gv(s) = gain / (s² + a1·s + a0)` from volts to velocity, position `G(s) = Gv(s)/s`, and the
//! drive's command limit.
//!
//! Units are in the type: [`FeedModel<Metre>`] is SI, as the parameter tables and the topics are;
//! [`FeedModel<Millimetre>`] is the paper's units, in which the controller's laws work (their gains
//! and adaptation rates were designed in mm). Only `gain` carries a length (a1 and a0 are 1/s and
//! 1/s² in either), and [`FeedModel::in_unit`] is the one conversion, through
//! [`LengthUnit::PER_METRE`], which the controller's signal boundary uses too. The paper's numbers
//! are written once, in its own units: [`FeedModel::PAPER`].
//!
//! A crate of its own rather than part of `feed_lti`: `feed_lti` is generic LTI arithmetic, while
//! this is the feed axis's model with its parameter rows (`feed_params`), which the controller,
//! the plant and feed_sim all need without DDS.
//!
//! ```
//! use feed_model::{FeedModel, Metre, Millimetre};
//! let si = FeedModel::<Millimetre>::PAPER.in_unit::<Metre>();
//! assert_eq!(si.gain, 7021589.65 / 1000.0); // m/(V·s³)
//! assert_eq!(si.in_unit::<Millimetre>(), FeedModel::PAPER);
//! ```

use std::fmt;
use std::marker::PhantomData;

use feed_params::{ParamSet, ParamSpec, Range, Value};
use nalgebra::{Matrix3, RowVector3, Vector3};

/// A unit of length the model can be written in.
pub trait LengthUnit: Copy + fmt::Debug + PartialEq + Send + Sync + 'static {
    /// How many of this unit make a metre.
    const PER_METRE: f64;
    /// The unit's symbol, for messages.
    const SYMBOL: &'static str;

    /// A length (or velocity, acceleration: anything linear in length) given in metres, in this unit.
    fn from_metres(value_m: f64) -> f64 {
        value_m * Self::PER_METRE
    }

    /// A length in this unit, in metres.
    fn to_metres(value: f64) -> f64 {
        value / Self::PER_METRE
    }
}

/// SI: the parameter tables, the topics and the plant simulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metre;

/// The paper's unit: the controller's laws and their design.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Millimetre;

impl LengthUnit for Metre {
    const PER_METRE: f64 = 1.0;
    const SYMBOL: &'static str = "m";
}

impl LengthUnit for Millimetre {
    const PER_METRE: f64 = 1000.0;
    const SYMBOL: &'static str = "mm";
}

/// The feed axis: the servo drive in speed mode `Gv(s) = gain / (s² + a1·s + a0)` (Eq. 4), the
/// position its integral (Eq. 5), and the command range the drive takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedModel<L: LengthUnit> {
    /// Numerator `b0` [L/(V·s³)]; the DC speed gain is `gain / a0` [L/s per V].
    pub gain: f64,
    /// Damping coefficient [1/s].
    pub a1: f64,
    /// Stiffness coefficient [1/s²].
    pub a0: f64,
    /// The drive takes commands within ±this [V]; beyond it the command saturates.
    pub command_limit_v: f64,
    unit: PhantomData<L>,
}

/// A single-input single-output state-space model with three states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateSpace3 {
    pub a: Matrix3<f64>,
    pub b: Vector3<f64>,
    pub c: RowVector3<f64>,
}

/// A model outside its parameter rows' ranges, with the reason a rejected parameter gets.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct ModelError {
    /// The parameter (row name) the error is about.
    pub name: &'static str,
    pub reason: String,
}

impl FeedModel<Millimetre> {
    /// The paper's identified model (Eq. 4): 7021589.65 / (s² + 67.3 s + 35284.37) mm/s per V, and
    /// the ±10 V command range of its drive.
    pub const PAPER: FeedModel<Millimetre> = FeedModel::from_coefficients(7_021_589.65, 67.3, 35_284.37, 10.0);
}

impl FeedModel<Metre> {
    /// [`FeedModel::PAPER`] in SI: the parameter tables' defaults.
    pub const PAPER_SI: FeedModel<Metre> = FeedModel::PAPER.in_unit::<Metre>();

    /// The model the rows of [`params`] describe (each already range-checked by the set).
    pub fn from_params(set: &ParamSet) -> Result<FeedModel<Metre>, ModelError> {
        FeedModel::new(set.f64(params::GAIN.name), set.f64(params::A1.name), set.f64(params::A0.name), set.f64(params::COMMAND_LIMIT_V.name))
    }
}

impl<L: LengthUnit> FeedModel<L> {
    const fn from_coefficients(gain: f64, a1: f64, a0: f64, command_limit_v: f64) -> FeedModel<L> {
        FeedModel { gain, a1, a0, command_limit_v, unit: PhantomData }
    }

    /// A model checked against the ranges of its parameter rows ([`params`]): a positive gain (the
    /// adaptive laws assume its sign), a stable speed loop (a1, a0 > 0, as a drive in speed mode
    /// is), a positive command limit.
    pub fn new(gain: f64, a1: f64, a0: f64, command_limit_v: f64) -> Result<FeedModel<L>, ModelError> {
        let model = FeedModel::from_coefficients(gain, a1, a0, command_limit_v);
        model.validate()?;
        Ok(model)
    }

    /// Checks every field (in SI) against its row of [`params`]; the first violation is returned.
    pub fn validate(&self) -> Result<(), ModelError> {
        let si = self.in_unit::<Metre>();
        let rows = [(&params::GAIN, si.gain), (&params::A1, si.a1), (&params::A0, si.a0), (&params::COMMAND_LIMIT_V, si.command_limit_v)];
        for (spec, value) in rows {
            spec.check(&Value::Double(value)).map_err(|reason| ModelError { name: spec.name, reason })?;
        }
        Ok(())
    }

    /// The same model with lengths in unit `M` (only the gain changes).
    pub const fn in_unit<M: LengthUnit>(&self) -> FeedModel<M> {
        FeedModel::from_coefficients(self.gain / L::PER_METRE * M::PER_METRE, self.a1, self.a0, self.command_limit_v)
    }

    /// Eq. 6: states `x = [position, velocity, acceleration]` (L, L/s, L/s²), phase-variable
    /// form of `G(s)`, measured output the position.
    ///
    /// ```
    /// use feed_model::FeedModel;
    /// let ss = FeedModel::PAPER.state_space();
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

    /// DC gain of the speed loop [L/s per V].
    pub fn dc_speed_gain(&self) -> f64 {
        self.gain / self.a0
    }

    /// Denominator `[d0, d1, d2]` of the position plant `gain / (s³ + d2·s² + d1·s + d0)`.
    pub fn position_denominator(&self) -> [f64; 3] {
        [0.0, self.a0, self.a1]
    }
}

/// The model's rows, the same in every node's parameter table (SI, as the tables are).
pub mod chip;

pub mod params {
    use super::*;

    const PAPER: FeedModel<Metre> = FeedModel::PAPER_SI;

    /// Every model row is a positive double that may change at run time (both nodes re-design or
    /// re-discretise on a change).
    const fn positive(name: &'static str, default: f64, max: f64, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Double(default), range: Range::DoubleAbove { min: 0.0, max }, unit, description, runtime: true }
    }

    pub const GAIN: ParamSpec = positive("model.gain_m_per_v_s3", PAPER.gain, 1e9, "m/(V·s³)",
        "Speed loop Gv(s) = gain/(s² + a1·s + a0), volts to m/s (Eq. 4): the numerator. The default is the paper's 7021589.65 mm/(V·s³) in SI.");
    pub const A1: ParamSpec = positive("model.a1", PAPER.a1, 1e6, "1/s",
        "Speed loop: coefficient of s in the denominator (damping); > 0 for a stable speed loop.");
    pub const A0: ParamSpec = positive("model.a0", PAPER.a0, 1e10, "1/s²",
        "Speed loop: constant term of the denominator (stiffness); > 0 for a stable speed loop.");
    pub const COMMAND_LIMIT_V: ParamSpec = positive("command_limit_v", PAPER.command_limit_v, 1000.0, "V",
        "Drive command saturation: commands are clamped to ±this value.");
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    #[test]
    fn state_space_realises_the_transfer_function() {
        // C (sI − A)^{-1} B at a test frequency must equal b0 / (s (s² + a1 s + a0)).
        let m = FeedModel::PAPER;
        let ss = m.state_space();
        for w in [1.0, 30.0, 187.8, 1000.0] {
            let s = Complex::new(0.0, w);
            let a = ss.a.map(|v| Complex::new(v, 0.0));
            let si_a = Matrix3::from_diagonal_element(s) - a;
            let x = si_a.try_inverse().unwrap() * ss.b.map(|v| Complex::new(v, 0.0));
            let expected = Complex::new(m.gain, 0.0) / (s * (s * s + s * m.a1 + m.a0));
            assert!((x[0] - expected).norm() < 1e-9 * expected.norm(), "w={w}: {} vs {expected}", x[0]);
        }
    }

    #[test]
    fn paper_model_has_the_errata_poles_and_dc_gain() {
        let m = FeedModel::PAPER;
        let mut found_osc = false;
        for e in m.state_space().a.complex_eigenvalues().iter() {
            if e.im.abs() > 1.0 {
                assert!((e.re + 33.65).abs() < 1e-6 && (e.im.abs() - 184.8).abs() < 0.05, "{e}");
                found_osc = true;
            } else {
                assert!(e.norm() < 1e-9);
            }
        }
        assert!(found_osc);
        assert!((m.dc_speed_gain() - 199.0).abs() < 0.5, "mm/s per V");
        assert!((FeedModel::PAPER_SI.dc_speed_gain() - 0.199).abs() < 0.5e-3, "m/s per V");
    }

    #[test]
    fn units_convert_exactly_both_ways_and_only_the_gain_changes() {
        let si = FeedModel::PAPER_SI;
        assert_eq!(si.gain, 7_021_589.65 / 1000.0);
        assert_eq!((si.a1, si.a0, si.command_limit_v), (67.3, 35_284.37, 10.0));
        assert_eq!(si.in_unit::<Millimetre>(), FeedModel::PAPER, "the controller designs on the paper's own numbers");
        assert_eq!(Millimetre::from_metres(0.05), 50.0);
        assert_eq!(Millimetre::to_metres(50.0), 0.05);
        assert_eq!(Metre::from_metres(0.05), 0.05);
        // The poles do not depend on the length unit; the DC gain scales with it.
        assert_eq!(si.state_space().a, FeedModel::PAPER.state_space().a);
    }

    #[test]
    fn the_rows_default_to_the_paper_and_the_checks_follow_the_rows() {
        let defaults: Vec<f64> = [params::GAIN, params::A1, params::A0, params::COMMAND_LIMIT_V]
            .iter()
            .map(|p| p.default.as_f64().unwrap())
            .collect();
        let si = FeedModel::PAPER_SI;
        assert_eq!(defaults, [si.gain, si.a1, si.a0, si.command_limit_v]);
        assert!(FeedModel::<Millimetre>::new(7e6, 67.3, 35e3, 10.0).is_ok());
        // The range is checked in SI whatever the unit: 2e9 mm/(V·s³) is 2e6 m/(V·s³), allowed.
        assert!(FeedModel::<Millimetre>::new(2e9, 67.3, 35e3, 10.0).is_ok());
        assert!(FeedModel::<Metre>::new(2e9, 67.3, 35e3, 10.0).is_err());
        for (bad, name) in [
            (FeedModel::<Millimetre>::new(0.0, 1.0, 1.0, 10.0), "model.gain_m_per_v_s3"),
            (FeedModel::new(-1.0, 1.0, 1.0, 10.0), "model.gain_m_per_v_s3"),
            (FeedModel::new(1.0, f64::NAN, 1.0, 10.0), "model.a1"),
            (FeedModel::new(1.0, -67.3, 1.0, 10.0), "model.a1"),
            (FeedModel::new(1.0, 1.0, 0.0, 10.0), "model.a0"),
            (FeedModel::new(1.0, 1.0, 1.0, 0.0), "command_limit_v"),
        ] {
            let err = bad.unwrap_err();
            assert_eq!(err.name, name, "{err}");
            assert!(err.reason.contains(name), "{err}");
        }
    }
}
