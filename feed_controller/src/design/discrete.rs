//! The matrix exponential, zero- and first-order-hold discretisation: [`feed_lti`]'s, re-exported
//! so the design API reads like python-control's (`design::expm`, `design::c2d_zoh`,
//! `design::c2d_foh`). Their [`LtiError`] converts into [`super::DesignError::Lti`].
//!
//! Why the first-order hold matters here: the reduced-order observer feeds `y` through a gain of
//! ≈ 4.7·10⁶; a zero-order hold on `y` treats a moving axis as standing still for a period, which
//! biases the acceleration estimate and costs 0.6 mm on the paper's sine (5.43 instead of 4.83 mm).
//!
//! ```
//! use nalgebra::Matrix2;
//! use feed_controller::design::expm;
//! // e^[[0, t], [−t, 0]] is a rotation by −t.
//! let t = 0.7_f64;
//! let e = expm(&Matrix2::new(0.0, t, -t, 0.0)).unwrap();
//! assert!((e - Matrix2::new(t.cos(), t.sin(), -t.sin(), t.cos())).amax() < 1e-15);
//! ```

pub use feed_lti::{c2d_foh, c2d_zoh, expm, LtiError};
