//! Pole placement with the discrete reduced-order observer (Section 2, Fig. 4).
//!
//! `u = N·r − K·x̂`, `x̂ = [y, v̂, â]` from the reduced-order observer of Eq. 14–16, discretised at the
//! loop rate: zero-order hold on the command (the drive holds it), first-order hold on the measured
//! position (the axis moves between samples; see [`crate::design::discrete::c2d_foh`]). So the
//! observer steps from sample k to k+1 when `y[k+1]` arrives, at the start of `update`.
//! The observer integrates the *applied* (saturated) command:
//! for this structure that is the whole anti-windup, because the observer is the controller's only
//! dynamic state. It then keeps describing the plant as it really is while the drive saturates or
//! while another law is in charge, and the feedback recovers without overshoot from saturation.
//!
//! Optional reference feed-forward (off by default; the paper has none):
//! `u = N·r + K_v·ṙ + K_a·r̈ − K·x̂` with `K_v = k2 + a0/b0`, `K_a = k3 + a1/b0`, i.e. `K·(x_ref − x̂)`
//! plus the speed loop's inverse `(a0·ṙ + a1·r̈)/b0` (the jerk term `r⃛/b0` is left out: the
//! reference carries no third derivative, and on the paper's 2 Hz sine it is 0.014 V).

use nalgebra::{Matrix2, RowVector3, Vector2, Vector3};

use crate::design::discrete::c2d_foh;
use crate::design::{self, c2d_zoh, DesignError, PlantModel, ReducedObserver};

use super::{ControlLaw, LawOutput, ReferenceMm};

/// A pole set as the parameter table gives it: real and imaginary parts, conjugate pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poles<const N: usize> {
    pub re: [f64; N],
    pub im: [f64; N],
}

/// The validated design of the pole-placement law: every matrix the loop needs, computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolePlacementDesign {
    pub model: PlantModel,
    pub poles: Poles<3>,
    pub observer_poles: Poles<2>,
    /// Sample period the observer is discretised for [s].
    pub dt_s: f64,
    /// State-feedback gain (paper units: V/mm, V/(mm/s), V/(mm/s²)).
    pub k: RowVector3<f64>,
    /// Reference gain for zero steady-state error [V/mm].
    pub n_ref: f64,
    /// The continuous observer (Eq. 14–16).
    pub observer: ReducedObserver,
    /// Its discretisation: `w[k+1] = phi·w[k] + gamma_u·u[k] + gamma_y0·y[k] + gamma_y1·y[k+1]`
    /// (zero-order hold on u, first-order hold on y).
    pub phi: Matrix2<f64>,
    pub gamma_u: Vector2<f64>,
    pub gamma_y0: Vector2<f64>,
    pub gamma_y1: Vector2<f64>,
    pub feedforward: bool,
    /// Feed-forward gains on ṙ [V/(mm/s)] and r̈ [V/(mm/s²)] (used only with `feedforward`).
    pub k_ff_velocity: f64,
    pub k_ff_acceleration: f64,
}

impl PolePlacementDesign {
    /// Designs `K` (Ackermann), `N`, the reduced-order observer and its discretisation at `dt_s`.
    pub fn new(
        model: PlantModel,
        poles: Poles<3>,
        observer_poles: Poles<2>,
        dt_s: f64,
        feedforward: bool,
    ) -> Result<PolePlacementDesign, DesignError> {
        let model = PlantModel::new(model.gain, model.a1, model.a0)?;
        let ss = model.state_space();
        let k = design::acker(&ss.a, &ss.b, &poles.re, &poles.im)?;
        let n_ref = design::reference_gain(&ss.a, &ss.b, &ss.c, &k)?;
        let observer = design::observer_gains(&ss, &observer_poles.re, &observer_poles.im)?;
        let (phi, gamma_u) = c2d_zoh::<2, 1, 3>(&observer.f, &observer.h_u, dt_s)?;
        let (_, gamma_y0, gamma_y1) = c2d_foh::<2, 1, 4>(&observer.f, &observer.h_y, dt_s)?;
        Ok(PolePlacementDesign {
            model,
            poles,
            observer_poles,
            dt_s,
            k,
            n_ref,
            observer,
            phi,
            gamma_u,
            gamma_y0,
            gamma_y1,
            feedforward,
            k_ff_velocity: k[1] + model.a0 / model.gain,
            k_ff_acceleration: k[2] + model.a1 / model.gain,
        })
    }
}

/// The running law: the designed matrices plus the observer state `w`.
#[derive(Clone, Debug)]
pub struct PolePlacement {
    design: PolePlacementDesign,
    w: Vector2<f64>,
    /// The measurement of the current sample (set by `update`).
    y_mm: f64,
    y_valid: bool,
    /// The previous sample's measurement and applied command, for the observer step at the next
    /// `update`; `pending` says they are valid.
    y_prev_mm: f64,
    u_prev_v: f64,
    pending: bool,
    estimate: Vector3<f64>,
}

impl PolePlacement {
    /// A law at rest (x̂ = 0); call [`ControlLaw::align`] to start it on a moving plant.
    pub fn new(design: &PolePlacementDesign) -> PolePlacement {
        PolePlacement {
            design: *design,
            w: Vector2::zeros(),
            y_mm: 0.0,
            y_valid: false,
            y_prev_mm: 0.0,
            u_prev_v: 0.0,
            pending: false,
            estimate: Vector3::zeros(),
        }
    }

    /// Takes over `old`'s state estimate and pending observer step (for a re-design between two
    /// cycles, e.g. new poles or a new rate): the estimate continues without a transient.
    pub fn carry_over(&mut self, old: &PolePlacement) {
        self.w = self.design.observer.w_for_state(&old.estimate);
        self.estimate = old.estimate;
        self.y_prev_mm = old.y_prev_mm;
        self.u_prev_v = old.u_prev_v;
        self.pending = old.pending;
        self.y_mm = old.y_mm;
        // `old.estimate` belongs to the sample whose step is pending, as `w` does.
        self.y_valid = false;
    }

    pub fn design(&self) -> &PolePlacementDesign {
        &self.design
    }

    /// The latest state estimate `x̂ = [position mm, velocity mm/s, acceleration mm/s²]`.
    pub fn estimate(&self) -> Vector3<f64> {
        self.estimate
    }

    /// The command for state estimate `x_hat` and reference `r` (no state change).
    fn control(&self, x_hat: &Vector3<f64>, r: &ReferenceMm) -> f64 {
        let d = &self.design;
        let feedback = (d.k * x_hat)[0];
        let feedforward = if d.feedforward {
            d.k_ff_velocity * r.velocity + d.k_ff_acceleration * r.acceleration
        } else {
            0.0
        };
        d.n_ref * r.position + feedforward - feedback
    }
}

impl ControlLaw for PolePlacement {
    fn update(&mut self, y_mm: f64, r: &ReferenceMm) -> LawOutput {
        if !y_mm.is_finite() {
            // Nothing to estimate from: no command, and the observer holds its state.
            self.y_valid = false;
            self.pending = false;
            return LawOutput {
                command_v: 0.0,
                velocity_mm_s: self.estimate[1],
                acceleration_mm_s2: self.estimate[2],
                reference_model_mm: f64::NAN,
            };
        }
        let d = &self.design;
        if self.pending {
            self.w = d.phi * self.w + d.gamma_u * self.u_prev_v + d.gamma_y0 * self.y_prev_mm + d.gamma_y1 * y_mm;
            self.pending = false;
        }
        self.y_mm = y_mm;
        self.y_valid = true;
        self.estimate = self.design.observer.estimate(&self.w, y_mm);
        LawOutput {
            command_v: self.control(&self.estimate, r),
            velocity_mm_s: self.estimate[1],
            acceleration_mm_s2: self.estimate[2],
            reference_model_mm: f64::NAN,
        }
    }

    fn applied(&mut self, u_applied_v: f64, _saturated: bool) {
        if !self.y_valid || !u_applied_v.is_finite() {
            return;
        }
        self.y_prev_mm = self.y_mm;
        self.u_prev_v = u_applied_v;
        self.pending = true;
        self.y_valid = false;
    }

    fn align(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, _u_v: f64) {
        let x = Vector3::new(y_mm, velocity_mm_s, acceleration_mm_s2);
        if x.iter().all(|v| v.is_finite()) {
            self.w = self.design.observer.w_for_state(&x);
            self.estimate = x;
            self.y_mm = y_mm;
            self.y_valid = false;
            self.pending = false;
        }
    }
}
