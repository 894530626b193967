//! Design functions in the manner of python-control's `statefbk`: small, pure, checked first.
//!
//! Everything here runs at configuration time (it may allocate and take microseconds); the laws
//! only use the matrices it returns. Sign convention throughout: state feedback `u = N·r − K·x`,
//! so `A − B·K` has the requested eigenvalues; observer gains `Ḡ` make `Ā11 − Ḡ·Ā21` have the
//! requested observer eigenvalues.
//!
//! - [`plant`]: the paper's plant `G(s) = b0/(s² + a1 s + a0) · 1/s` ([`feed_model`]'s, in mm).
//! - [`placement`]: controllability, characteristic polynomials of pole sets, Ackermann's formula,
//!   the reference gain for zero steady-state error.
//! - [`observer`]: the reduced-order observer of Section 2.2 (Eq. 9–16).
//! - [`extended_observer`]: beyond the paper: the extended-state observer and integral-action gains.
//! - [`discrete`]: the matrix exponential, zero- and first-order-hold discretisation (re-exported
//!   from `feed_lti`).

pub mod discrete;
pub mod extended_observer;
pub mod observer;
pub mod placement;
pub mod plant;

/// Poles are complex numbers, as python-control takes them.
pub use nalgebra::Complex;
pub use discrete::{c2d_foh, c2d_zoh, expm, LtiError};
pub use extended_observer::{extended_state_observer, integral_gains, ExtendedObserver};
pub use observer::{observer_gains, ReducedObserver};
pub use placement::{
    acker, characteristic_polynomial, controllability_matrix, controllability_rank, reference_gain,
};
pub use plant::{PlantModel, StateSpace3};

/// Why a design could not be made. Each names what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("the system is not controllable: the controllability matrix has rank {rank}, it needs full rank")]
    NotControllable { rank: usize },
    #[error("the measured output does not observe the hidden states: observability rank {rank}, it needs full rank")]
    NotObservable { rank: usize },
    #[error("{what}: expected {expected} poles, got {got}")]
    PoleCount { what: &'static str, expected: usize, got: usize },
    #[error("{what}: the pole {re}{im:+}j has no complex-conjugate partner; complex poles must come in conjugate pairs")]
    NotConjugate { what: &'static str, re: f64, im: f64 },
    #[error("{what} must be finite, got {value}")]
    NonFinite { what: &'static str, value: f64 },
    #[error("{what} must not be zero")]
    Zero { what: &'static str },
    #[error("{what} is singular, the design cannot be completed")]
    Singular { what: &'static str },
    /// The plant model is outside its parameter rows' ranges.
    #[error(transparent)]
    Model(#[from] feed_model::ModelError),
    /// The matrix exponential or a discretisation failed (bad sample period, non-finite matrix).
    #[error(transparent)]
    Lti(#[from] LtiError),
}

/// Checks that `value` is finite, naming it in the error.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DesignError::NonFinite { what, value })
    }
}
