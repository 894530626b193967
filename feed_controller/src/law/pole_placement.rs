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

//!
//! Beyond the paper (see `beyond-the-paper.md`; all off in `paper.yaml`):
//! - `observer.kind = extended_state`: the extended-state observer of
//!   [`crate::design::extended_state_observer`] replaces the reduced-order one for `x̂`, and the
//!   law adds its disturbance estimate `d̂`. Both observers always run on the same net input, so a
//!   live switch of the kind finds the other converged.
//! - Feed-forward `u_ff = K·[r, ṙ, r̈] + (r⃛ + a1·r̈ + a0·ṙ)/b0`: the state part at `t + δ`,
//!   where the feedback's (predicted) state is, the plant's inverse at `t + δ + Ts/2`: the
//!   command is held over the coming period, so its mean effect is that of the middle.
//! - Integral action on `y − r` with the gains of [`crate::design::integral_gains`]; frozen on
//!   saturated samples and bounded (anti-windup).
//! - Delay compensation: with a known command delay `δ`, the plant sees the previous command
//!   until `t + δ`. The observers integrate that split exactly, and the feedback acts on the state
//!   predicted to `t + δ` under the previous command.
//! - The observers integrate the *net* input `u_applied − u_friction_compensation`, so a friction
//!   compensation (which cancels friction the model does not have) does not bias them.

use nalgebra::{Complex, Matrix2, Matrix3, RowVector3, Vector2, Vector3};

use crate::design::discrete::c2d_foh;
use crate::design::{self, c2d_zoh, DesignError, ExtendedObserver, PlantModel, ReducedObserver};

use super::{interpolate, ControlLaw, LawOutput, ReferenceMm, MAX_BRIDGED_PERIODS};

/// The validated design of the pole-placement law: every matrix the loop needs, computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolePlacementDesign {
    pub model: PlantModel,
    /// Closed-loop poles of `A − B·K` (complex ones in conjugate pairs).
    pub poles: [Complex<f64>; 3],
    /// Poles of the reduced-order observer.
    pub observer_poles: [Complex<f64>; 2],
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
    /// Beyond the paper: observer kind, ESO, integral action, delay (defaults: the paper's law).
    pub extensions: PolePlacementExtensions,
    /// The discrete extended-state observer (designed at `dt_s` for the delay).
    pub eso: ExtendedObserver,
    /// The correction gain `L` of the same ESO designed for a sample interval of `n = i + 2`
    /// periods, for the sample after a gap of `i + 1` lost ones: the ESO predicts over the gap
    /// under the commands applied and corrects once with the gain its length calls for
    /// ([`ControlLaw::bridge`]; the prediction is the one-period model's, composed). None where
    /// that interval cannot be designed for (at 10 Hz, 1500 rad/s poles over 0.3 s and more
    /// leave the disturbance unobservable in double precision): the ESO then corrects with its
    /// one-period gain.
    pub eso_over_gap: [Option<Vector3<f64>>; MAX_BRIDGED_PERIODS as usize],
    /// The reduced observer's share of the delayed previous command (0 without delay; `gamma_u`
    /// is then the rest of the period).
    pub gamma_u_prev: Vector2<f64>,
    /// Feedback gain used with integral action (`k` otherwise) and the integral gain [V/(mm·s)].
    pub k_integral: RowVector3<f64>,
    pub k_i: f64,
    /// State prediction over the delay under a held input: `x(t+δ) = predict_phi·x + predict_gamma·u`.
    pub predict_phi: Matrix3<f64>,
    pub predict_gamma: Vector3<f64>,
}

/// Which observer gives the state estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObserverKind {
    /// The paper's reduced-order observer of velocity and acceleration.
    ReducedOrder,
    /// Velocity, acceleration and a lumped input disturbance, cancelled by the law.
    ExtendedState,
}

impl ObserverKind {
    pub fn name(self) -> &'static str {
        match self {
            ObserverKind::ReducedOrder => "reduced_order",
            ObserverKind::ExtendedState => "extended_state",
        }
    }
    pub fn from_name(name: &str) -> Option<ObserverKind> {
        match name {
            "reduced_order" => Some(ObserverKind::ReducedOrder),
            "extended_state" => Some(ObserverKind::ExtendedState),
            _ => None,
        }
    }
}

/// The design inputs beyond the paper's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolePlacementExtensions {
    pub observer_kind: ObserverKind,
    /// The ESO's three poles [rad/s].
    pub eso_poles: [Complex<f64>; 3],
    pub integral: bool,
    /// The fourth closed-loop pole that integral action adds [rad/s], < 0.
    pub integral_pole: f64,
    /// Bound on the integral's share of the command [V].
    pub integral_limit_v: f64,
    /// Known command delay the law predicts over [s], 0 ≤ δ < period.
    pub delay_s: f64,
    /// While the reference holds still and |r − y| is within this band [mm], the ESO's
    /// disturbance estimate is held (0 = never).
    pub hold_deadband_mm: f64,
}

impl Default for PolePlacementExtensions {
    fn default() -> Self {
        PolePlacementExtensions {
            observer_kind: ObserverKind::ReducedOrder,
            eso_poles: [Complex::new(-1500.0, 0.0); 3],
            integral: false,
            integral_pole: -100.0,
            integral_limit_v: 10.0,
            delay_s: 0.0,
            hold_deadband_mm: 0.0,
        }
    }
}

impl PolePlacementDesign {
    /// Designs `K` (Ackermann), `N`, the reduced-order observer and its discretisation at `dt_s`.
    pub fn new(
        model: PlantModel,
        poles: [Complex<f64>; 3],
        observer_poles: [Complex<f64>; 2],
        dt_s: f64,
        feedforward: bool,
    ) -> Result<PolePlacementDesign, DesignError> {
        model.validate()?;
        let ss = model.state_space();
        let k = design::acker(&ss.a, &ss.b, &poles)?;
        let n_ref = design::reference_gain(&ss.a, &ss.b, &ss.c, &k)?;
        let observer = design::observer_gains(&ss, &observer_poles)?;
        let (phi, gamma_u) = c2d_zoh::<2, 1, 3>(&observer.f, &observer.h_u, dt_s)?;
        let (_, gamma_y0, gamma_y1) = c2d_foh::<2, 1, 4>(&observer.f, &observer.h_y, dt_s)?;
        let extensions = PolePlacementExtensions::default();
        let eso = design::extended_state_observer(&model, &extensions.eso_poles, dt_s, 0.0)?;
        let eso_over_gap = eso_over_gaps(&model, &extensions.eso_poles, dt_s, 0.0);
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
            extensions,
            eso,
            eso_over_gap,
            gamma_u_prev: Vector2::zeros(),
            k_integral: k,
            k_i: 0.0,
            predict_phi: Matrix3::identity(),
            predict_gamma: Vector3::zeros(),
        })
    }

    /// The same design with the extensions beyond the paper (ESO, integral action, delay).
    pub fn with_extensions(mut self, ext: PolePlacementExtensions) -> Result<PolePlacementDesign, DesignError> {
        let dt = self.dt_s;
        let delay = design::finite("delay_compensation_s", ext.delay_s)?;
        if !(0.0..dt).contains(&delay) {
            return Err(DesignError::NonFinite { what: "delay_compensation_s (must be ≥ 0 and below one period)", value: delay });
        }
        let eso = design::extended_state_observer(&self.model, &ext.eso_poles, dt, delay)?;
        // Over a period the input is u[k−1] for δ, then u[k]: Γ_prev = Φ(dt−δ)·Γ(δ), Γ = Γ(dt−δ).
        let (phi2, gamma2) = c2d_zoh::<2, 1, 3>(&self.observer.f, &self.observer.h_u, dt)?;
        let ss = self.model.state_space();
        if delay > 0.0 {
            let (r_late_phi, r_late) = c2d_zoh::<2, 1, 3>(&self.observer.f, &self.observer.h_u, dt - delay)?;
            let (_, r_early) = c2d_zoh::<2, 1, 3>(&self.observer.f, &self.observer.h_u, delay)?;
            self.gamma_u = r_late;
            self.gamma_u_prev = r_late_phi * r_early;
            let (pp, pg) = c2d_zoh::<3, 1, 4>(&ss.a, &ss.b, delay)?;
            self.predict_phi = pp;
            self.predict_gamma = pg;
        } else {
            self.gamma_u = gamma2;
            self.gamma_u_prev = Vector2::zeros();
            self.predict_phi = Matrix3::identity();
            self.predict_gamma = Vector3::zeros();
        }
        self.phi = phi2;
        self.eso = eso;
        self.eso_over_gap = eso_over_gaps(&self.model, &ext.eso_poles, dt, delay);
        if ext.integral {
            let (k, ki) = design::integral_gains(&self.model, &self.poles, ext.integral_pole)?;
            self.k_integral = k;
            self.k_i = ki;
        } else {
            self.k_integral = self.k;
            self.k_i = 0.0;
        }
        self.extensions = ext;
        Ok(self)
    }

    /// The feedback gain in use (with or without integral action).
    pub fn feedback_gain(&self) -> RowVector3<f64> {
        if self.extensions.integral {
            self.k_integral
        } else {
            self.k
        }
    }
}

/// [`PolePlacementDesign::eso_over_gap`]: the gain of the ESO at `n·dt_s`, n = 2 ..= MAX_BRIDGED_PERIODS + 1.
fn eso_over_gaps(model: &PlantModel, poles: &[Complex<f64>], dt_s: f64, delay_s: f64) -> [Option<Vector3<f64>>; MAX_BRIDGED_PERIODS as usize] {
    std::array::from_fn(|i| design::extended_state_observer(model, poles, (i + 2) as f64 * dt_s, delay_s).ok().map(|eso| eso.l))
}

/// The running law: the designed matrices plus the observer states.
#[derive(Clone, Debug)]
pub struct PolePlacement {
    design: PolePlacementDesign,
    w: Vector2<f64>,
    /// The measurement of the current sample (set by `update`).
    y_mm: f64,
    y_valid: bool,
    /// The previous sample's measurement and applied net command, for the observer step at the
    /// next `update`; `pending` says they are valid. `u_prev_prev_v` is the one before (it holds
    /// for the delay at the start of the period).
    y_prev_mm: f64,
    /// The position the ESO steps from at the next `update`: `y_prev_mm` (over a gap too), or
    /// after a gap it predicted over, the position its model predicted at the last missing sample.
    eso_y_prev_mm: f64,
    u_prev_v: f64,
    u_prev_prev_v: f64,
    /// After a gap: its length in periods (≥ 2; 1 without one), for the ESO's correction at the
    /// next `update`.
    eso_gap: u32,
    pending: bool,
    estimate: Vector3<f64>,
    /// ESO estimates [v, a, d].
    eso_estimate: Vector3<f64>,
    /// ∫(y − r) dt [mm·s] and the reference of this sample for it.
    integral_mm_s: f64,
    r_mm: f64,
    /// Whether the last applied command was saturated (the integral stays frozen over a gap
    /// under a saturated held command).
    saturated: bool,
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
            eso_y_prev_mm: 0.0,
            u_prev_v: 0.0,
            u_prev_prev_v: 0.0,
            eso_gap: 1,
            pending: false,
            estimate: Vector3::zeros(),
            eso_estimate: Vector3::zeros(),
            integral_mm_s: 0.0,
            r_mm: 0.0,
            saturated: false,
        }
    }

    /// Takes over `old`'s state estimates, integral and pending observer step (for a re-design
    /// between two cycles, e.g. new poles, a new rate or observer kind): the estimates continue
    /// without a transient.
    pub fn carry_over(&mut self, old: &PolePlacement) {
        self.w = self.design.observer.w_for_state(&old.reduced_estimate());
        self.estimate = old.estimate;
        self.eso_estimate = old.eso_estimate;
        self.y_prev_mm = old.y_prev_mm;
        self.eso_y_prev_mm = old.eso_y_prev_mm;
        self.u_prev_v = old.u_prev_v;
        self.u_prev_prev_v = old.u_prev_prev_v;
        self.eso_gap = old.eso_gap;
        self.pending = old.pending;
        self.y_mm = old.y_mm;
        self.r_mm = old.r_mm;
        self.saturated = old.saturated;
        // Integral action switched on starts from zero (the bumpless offset covers the rest).
        self.integral_mm_s = if self.design.extensions.integral { old.integral_mm_s } else { 0.0 };
        // `old.estimate` belongs to the sample whose step is pending, as `w` does.
        self.y_valid = false;
    }

    pub fn design(&self) -> &PolePlacementDesign {
        &self.design
    }

    /// The latest state estimate `x̂ = [position mm, velocity mm/s, acceleration mm/s²]` of the
    /// observer in use.
    pub fn estimate(&self) -> Vector3<f64> {
        self.estimate
    }

    /// The ESO's estimate of the lumped input disturbance [V] (beyond what a friction
    /// compensation already cancels); it runs whichever observer the law uses.
    pub fn disturbance_estimate_v(&self) -> f64 {
        self.eso_estimate[2]
    }

    /// A compensation of `compensation_v` [V] the net input no longer subtracts: from now on it is
    /// part of the lumped disturbance, and the pending observer step's inputs are counted as the
    /// new net input counts them (`u + c`, `d̂ + c`: the same `u − d̂`, so nothing jumps).
    pub fn reattribute_input_v(&mut self, compensation_v: f64) {
        if !compensation_v.is_finite() {
            return;
        }
        self.eso_estimate[2] += compensation_v;
        self.u_prev_v += compensation_v;
        self.u_prev_prev_v += compensation_v;
    }

    /// The position [mm] the ESO's model predicts at the next sample under the commands applied
    /// (NaN before a command was applied to this sample): where a plan for the next period
    /// assumes the axis will be.
    pub fn predicted_position_mm(&self) -> f64 {
        if !self.pending {
            return f64::NAN;
        }
        self.design.eso.predict(&self.eso_estimate, self.eso_y_prev_mm, self.u_prev_v, self.u_prev_prev_v).1
    }

    /// ∫(y − r) dt of the integral action [mm·s].
    pub fn integral_mm_s(&self) -> f64 {
        self.integral_mm_s
    }

    fn reduced_estimate(&self) -> Vector3<f64> {
        self.design.observer.estimate(&self.w, self.y_mm)
    }

    /// The command for state estimate `x_hat`, disturbance estimate `d_hat` and reference `r`.
    fn control(&self, x_hat: &Vector3<f64>, d_hat: f64, r: &ReferenceMm) -> f64 {
        let d = &self.design;
        let ext = &d.extensions;
        // The plant keeps the previous command until t + δ: act on the state it will be in then.
        let x = if ext.delay_s > 0.0 {
            d.predict_phi * x_hat + d.predict_gamma * (self.u_prev_v - d_hat)
        } else {
            *x_hat
        };
        let k = d.feedback_gain();
        let mut u = if d.feedforward {
            let f = &r.feedforward;
            let x_ref = Vector3::new(f.position, f.velocity, f.acceleration);
            let inverse = (f.mid_jerk + d.model.a1 * f.mid_acceleration + d.model.a0 * f.mid_velocity) / d.model.gain;
            (k * (x_ref - x))[0] + inverse
        } else {
            let n = if ext.integral { k[0] } else { d.n_ref };
            n * r.position - (k * x)[0]
        };
        if ext.observer_kind == ObserverKind::ExtendedState {
            u += d_hat;
        }
        if ext.integral {
            u -= (d.k_i * self.integral_mm_s).clamp(-ext.integral_limit_v, ext.integral_limit_v);
        }
        u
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
            self.w = d.phi * self.w
                + d.gamma_u * self.u_prev_v
                + d.gamma_u_prev * self.u_prev_prev_v
                + d.gamma_y0 * self.y_prev_mm
                + d.gamma_y1 * y_mm;
            let held_d = self.eso_estimate[2];
            // After a gap the ESO has predicted up to the last missing sample (`bridge`); the
            // correction is the one its design for the whole gap's length calls for.
            let over_gap = self.eso_gap.checked_sub(2).and_then(|i| d.eso_over_gap.get(i as usize).copied().flatten());
            self.eso_estimate = match over_gap {
                Some(gain) => {
                    let (predicted, predicted_y) = d.eso.predict(&self.eso_estimate, self.eso_y_prev_mm, self.u_prev_v, self.u_prev_prev_v);
                    predicted + gain * (y_mm - predicted_y)
                }
                None => d.eso.step(&self.eso_estimate, self.eso_y_prev_mm, self.u_prev_v, self.u_prev_prev_v, y_mm),
            };
            self.eso_gap = 1;
            // Holding still within the dead band: the disturbance estimate stops, or the axis held
            // by static friction would see it ramp to breakaway and hunt (stick-slip) around r.
            let band = d.extensions.hold_deadband_mm;
            if band > 0.0 && r.velocity == 0.0 && r.acceleration == 0.0 && (r.position - y_mm).abs() <= band {
                self.eso_estimate[2] = held_d;
            }
            self.pending = false;
        }
        self.y_mm = y_mm;
        self.r_mm = r.position;
        self.y_valid = true;
        self.estimate = match d.extensions.observer_kind {
            ObserverKind::ReducedOrder => d.observer.estimate(&self.w, y_mm),
            ObserverKind::ExtendedState => Vector3::new(y_mm, self.eso_estimate[0], self.eso_estimate[1]),
        };
        let d_hat = self.eso_estimate[2];
        LawOutput {
            command_v: self.control(&self.estimate, d_hat, r),
            velocity_mm_s: self.estimate[1],
            acceleration_mm_s2: self.estimate[2],
            reference_model_mm: f64::NAN,
        }
    }

    fn applied(&mut self, u_applied_v: f64, saturated: bool) {
        if !self.y_valid || !u_applied_v.is_finite() {
            return;
        }
        // Anti-windup: a saturated sample does not integrate (the drive could not act on it).
        if self.design.extensions.integral && !saturated && self.r_mm.is_finite() {
            let limit = self.design.extensions.integral_limit_v / self.design.k_i.abs().max(f64::MIN_POSITIVE);
            self.integral_mm_s = (self.integral_mm_s + (self.y_mm - self.r_mm) * self.design.dt_s).clamp(-limit, limit);
        }
        self.y_prev_mm = self.y_mm;
        self.eso_y_prev_mm = self.y_mm;
        self.u_prev_prev_v = self.u_prev_v;
        self.u_prev_v = u_applied_v;
        self.saturated = saturated;
        self.pending = true;
        self.y_valid = false;
    }

    /// Over each missing period, under `gap_v` (the first one still splits at δ between the two
    /// last commands, as a normal step does):
    /// - the reduced-order observer, which takes the position as an input (first-order hold),
    ///   steps on the position interpolated between the two samples;
    /// - the ESO, which carries its own model of the position, predicts up to the last missing
    ///   sample and corrects once at the next `update` with the gain of its design for the whole
    ///   gap ([`PolePlacementDesign::eso_over_gap`]), the correction the gap's length calls for.
    ///   (Interpolated positions, which the drive's commands did not produce, drove its
    ///   disturbance estimate: 20 V command steps at 10 % loss with the default 1500 rad/s poles;
    ///   predicting over the gap and correcting with the one-period gain left it ringing: 20
    ///   saturated cycles of 4,500.) Beyond the designed lengths it predicts every period.
    /// - the integral accumulates the interpolated `y − r` unless the held command saturates.
    fn bridge(&mut self, missing: u32, y_mm: f64, r: &ReferenceMm, gap_v: f64) {
        if !self.pending || !y_mm.is_finite() || !r.position.is_finite() || !gap_v.is_finite() {
            return;
        }
        let d = &self.design;
        let (y_then, r_then, n) = (self.y_prev_mm, self.r_mm, missing + 1);
        if self.design.eso_over_gap.get(n as usize - 2).is_some_and(|e| e.is_some()) {
            self.eso_gap = n;
        }
        let integrate = d.extensions.integral && !self.saturated && r_then.is_finite();
        let limit = d.extensions.integral_limit_v / d.k_i.abs().max(f64::MIN_POSITIVE);
        for i in 1..n {
            let y_i = interpolate(y_then, y_mm, i, n);
            self.w = d.phi * self.w
                + d.gamma_u * self.u_prev_v
                + d.gamma_u_prev * self.u_prev_prev_v
                + d.gamma_y0 * self.y_prev_mm
                + d.gamma_y1 * y_i;
            let (eso, y_predicted) = d.eso.predict(&self.eso_estimate, self.eso_y_prev_mm, self.u_prev_v, self.u_prev_prev_v);
            self.eso_estimate = eso;
            self.eso_y_prev_mm = y_predicted;
            if integrate {
                let r_i = interpolate(r_then, r.position, i, n);
                self.integral_mm_s = (self.integral_mm_s + (y_i - r_i) * d.dt_s).clamp(-limit, limit);
            }
            self.y_prev_mm = y_i;
            self.u_prev_prev_v = self.u_prev_v;
            self.u_prev_v = gap_v;
        }
    }

    fn align(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64, u_v: f64) {
        let x = Vector3::new(y_mm, velocity_mm_s, acceleration_mm_s2);
        if x.iter().all(|v| v.is_finite()) {
            self.w = self.design.observer.w_for_state(&x);
            self.eso_estimate = Vector3::new(velocity_mm_s, acceleration_mm_s2, 0.0);
            self.estimate = x;
            self.y_mm = y_mm;
            self.y_valid = false;
            self.pending = false;
            self.integral_mm_s = 0.0;
            if u_v.is_finite() {
                self.u_prev_v = u_v;
                self.u_prev_prev_v = u_v;
            }
        }
    }
}
