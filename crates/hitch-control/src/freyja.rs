//! Freyja's LQG translational controller (Kulkarni, Gao, Liu & Duan, *Freyja: A Full Multirotor
//! System for Agile & Precise Outdoor Flights*, ICRA 2021), written in ENU.
//!
//! The vehicle with its attitude loop is modelled as the feedback-linearized system of eqs.
//! (2)–(4): state `x = [p, v, ψ]` (world frame), input `u = [a, ψ̇]`, `ẋ = A x + B u` with
//!
//! ```text
//! A = [[0₃, I₃, 0], [0₃, 0₃, 0], [0, 0, 0]],   B = [[0₃, 0], [I₃, 0], [0, 1]].
//! ```
//!
//! The command is `u = u_fb + u_bc + u_ff` (eq. (8)):
//! - `u_fb = −K (x − x_r)` (eq. (9)), `K` the LQR gain of `(A, B, Q, R)` (the heading error
//!   wrapped to (−π, π]); by default from the continuous Riccati equation, as the open-source
//!   Freyja does (its shipped gain, 1.118 on position and 1.4995 on velocity for the horizontal
//!   axes, is reproduced to four digits by `lqr` from its `Q`, `R` — a unit test checks it), or
//!   from the discrete one for the controller's period ([`LqrDesign::Discrete`]);
//! - `u_bc = −[I₃; 0] b̂` (eq. (10)): the disturbance acceleration `b̂` of the
//!   [`crate::bias_observer::BiasObserver`], faded in over `ramp_time` by the C¹ smoothstep
//!   `3s² − 2s³` when compensation is switched on (Freyja fades in with `min(1, s³)`, which has a
//!   kink at the end);
//! - `u_ff = [I₃; 0] p̈_r` (eq. (11)): the reference acceleration. No yaw feedforward, as in the
//!   paper.
//!
//! Both compensation and feedforward are switchable at run time
//! ([`FreyjaController::set_bias_compensation`], [`FreyjaController::set_feedforward`]) and on a
//! schedule ([`Switch`]): the hover-in-wind case switches compensation on mid-flight. As in Freyja the
//! observer starts when compensation comes on and forgets its biases when it goes off, so the
//! convergence after activation is the paper's; `observer_always_on` keeps it running (its
//! estimate is then ready at activation). It is fed the command actually sent.
//!
//! The output is an [`AccelerationCmd`] with the heading held at the current yaw and `ψ̇ = u₄`
//! as the yaw-rate feedforward, which realises `ψ̇ = u₄` of the model through the attitude layer;
//! [`crate::layers::AccelerationInversion`] with the controller's model mass inverts eq. (1), and
//! the attitude, rate and allocation layers take it to the rotors, as the autopilot's inner loop
//! does in the paper.
//!
//! ```
//! use hitch_control::freyja::{FreyjaController, FreyjaParams};
//! use hitch_core::{Controller, FlatReference, RigidBodyState};
//! use nalgebra::Vector3;
//!
//! let mut c = FreyjaController::new(FreyjaParams::default()).unwrap();
//! // Freyja's own gain: 1.118 on the horizontal position error.
//! assert!((c.design().k[(0, 0)] - 1.118).abs() < 1e-3);
//! let x = RigidBodyState::at_rest(Vector3::new(0.5, 0.0, 1.0));
//! let a = c.update(0.0, &x, &(), &FlatReference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0));
//! assert!(a.a_w.x < 0.0); // back towards the reference
//! ```

use crate::bias_observer::{BiasObserver, BiasObserverParams};
use crate::riccati::{LqrGain, RiccatiError, c64, dlqr, lqr};
use hitch_core::error::check_positive;
use hitch_core::{AccelerationCmd, Controller, Diagnostics, FlatReference, ParamError, RigidBodyState};
use nalgebra::{DMatrix, SMatrix, SVector, Vector3};
use std::f64::consts::{PI, TAU};

/// A switch that is on or off from a given time: `initial` until the first change, then each
/// `(time, on)` change in time order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Switch {
    /// State before the first change.
    pub initial: bool,
    /// `(time s, on)` changes, sorted by time.
    pub changes: Vec<(f64, bool)>,
}

impl Switch {
    /// Always `on`.
    pub fn constant(on: bool) -> Self {
        Self { initial: on, changes: Vec::new() }
    }
    /// Off, then on from `t`.
    pub fn on_from(t: f64) -> Self {
        Self { initial: false, changes: vec![(t, true)] }
    }
    /// The state at time `t`.
    pub fn at(&self, t: f64) -> bool {
        self.changes.iter().rev().find(|(tc, _)| t >= *tc).map_or(self.initial, |(_, on)| *on)
    }
    /// Check the change times: finite, sorted.
    pub fn validate(&self, field: &str) -> Result<(), ParamError> {
        let mut last = f64::NEG_INFINITY;
        for (i, (t, _)) in self.changes.iter().enumerate() {
            if !t.is_finite() || *t < last {
                return Err(ParamError::new(format!("{field}[{i}]"), *t, "finite times in increasing order"));
            }
            last = *t;
        }
        Ok(())
    }
}

/// Which Riccati equation the gain comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LqrDesign {
    /// Continuous-time LQR of `(A, B, Q, R)`, as the open-source Freyja.
    Continuous,
    /// Discrete-time LQR for a controller at `period` seconds: the exact zero-order-hold model
    /// `A_d = I + A h`, `B_d = B h + A B h²/2` (A² = 0), weights `Q h`, `R h`.
    Discrete {
        /// Controller period (s).
        period: f64,
    },
}

/// Parameters of [`FreyjaController`].
#[derive(Debug, Clone, PartialEq)]
pub struct FreyjaParams {
    /// State weight diagonal for `[p (3), v (3), ψ]`; Freyja: `(1, 1, 8, 0.01, 0.01, 0.1, 1)`.
    pub q: [f64; 7],
    /// Input weight diagonal for `[a (3), ψ̇]`; Freyja: `(0.8, 0.8, 0.8, 1)`.
    pub r: [f64; 4],
    /// Which Riccati equation.
    pub design: LqrDesign,
    /// The bias observer's tuning.
    pub observer: BiasObserverParams,
    /// When bias compensation is on.
    pub bias_compensation: Switch,
    /// When the acceleration feedforward is on.
    pub feedforward: Switch,
    /// Fade-in time of the bias compensation (s); Freyja: 1.5 s.
    pub ramp_time: f64,
    /// Run the observer while compensation is off too (its estimate is then ready when
    /// compensation comes on). Off by default, as in Freyja: the observer starts when
    /// compensation is switched on and forgets its biases when it is switched off.
    pub observer_always_on: bool,
}

impl Default for FreyjaParams {
    /// The open-source Freyja's tuning: `Q`, `R` above, its observer, continuous LQR,
    /// compensation and feedforward on, 1.5 s fade-in.
    fn default() -> Self {
        Self {
            q: [1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 1.0],
            r: [0.8, 0.8, 0.8, 1.0],
            design: LqrDesign::Continuous,
            observer: BiasObserverParams::freyja(),
            bias_compensation: Switch::constant(true),
            feedforward: Switch::constant(true),
            ramp_time: 1.5,
            observer_always_on: false,
        }
    }
}

/// Why a [`FreyjaController`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FreyjaError {
    /// A parameter out of its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The LQR design failed (e.g. a weight that is not positive definite).
    #[error("LQR design: {0}")]
    Riccati(#[from] RiccatiError),
}

/// The LQR design a controller uses, for reports: model, weights, gain and closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct FreyjaDesign {
    /// `A` (7 × 7) of the model the gain was designed on (continuous, or discrete).
    pub a: DMatrix<f64>,
    /// `B` (7 × 4).
    pub b: DMatrix<f64>,
    /// `Q` (7 × 7) as used.
    pub q: DMatrix<f64>,
    /// `R` (4 × 4) as used.
    pub r: DMatrix<f64>,
    /// Gain `K` (4 × 7).
    pub k: DMatrix<f64>,
    /// Eigenvalues of `A − BK`.
    pub closed_loop_eigenvalues: Vec<c64>,
    /// Relative residual of the Riccati solution.
    pub residual: f64,
}

/// The feedback-linearized model's `(A, B)`.
pub fn model() -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(7, 7);
    let mut b = DMatrix::zeros(7, 4);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
        b[(3 + i, i)] = 1.0;
    }
    b[(6, 3)] = 1.0;
    (a, b)
}

/// Freyja's controller; see the module docs.
#[derive(Debug, Clone)]
pub struct FreyjaController {
    params: FreyjaParams,
    k: SMatrix<f64, 4, 7>,
    design: FreyjaDesign,
    observer: BiasObserver,
    /// Time the compensation last came on, when it is on.
    comp_since: Option<f64>,
    last_t: Option<f64>,
    next_observer_t: f64,
    last_u: Vector3<f64>,
    // Last update's parts, for diagnostics.
    u_fb: SVector<f64, 4>,
    u_bc: Vector3<f64>,
    u_ff: Vector3<f64>,
    fade: f64,
    ff_on: bool,
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl FreyjaController {
    /// Design the gain and build the observer; errors name the parameter.
    pub fn new(params: FreyjaParams) -> Result<Self, FreyjaError> {
        params.observer.validate().map_err(|e| e.within("observer"))?;
        params.bias_compensation.validate("bias_compensation")?;
        params.feedforward.validate("feedforward")?;
        hitch_core::error::check_non_negative("ramp_time", params.ramp_time)?;
        for (i, q) in params.q.iter().enumerate() {
            if !(q.is_finite() && *q >= 0.0) {
                return Err(ParamError::new(format!("q[{i}]"), *q, "finite and >= 0 (Q ⪰ 0)").into());
            }
        }
        for (i, r) in params.r.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0) {
                return Err(ParamError::new(format!("r[{i}]"), *r, "finite and > 0 (R ≻ 0)").into());
            }
        }
        let (a, b) = model();
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&params.q));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&params.r));
        let (a, b, q, r, g): (_, _, _, _, LqrGain) = match params.design {
            LqrDesign::Continuous => {
                let g = lqr(&a, &b, &q, &r)?;
                (a, b, q, r, g)
            }
            LqrDesign::Discrete { period } => {
                check_positive("design.period", period)?;
                let h = period;
                let ad = DMatrix::identity(7, 7) + &a * h;
                let bd = &b * h + &a * &b * (0.5 * h * h);
                let (qd, rd) = (q * h, r * h);
                let g = dlqr(&ad, &bd, &qd, &rd)?;
                (ad, bd, qd, rd, g)
            }
        };
        let k = SMatrix::<f64, 4, 7>::from_fn(|i, j| g.k[(i, j)]);
        let design = FreyjaDesign {
            a,
            b,
            q,
            r,
            k: g.k,
            closed_loop_eigenvalues: g.closed_loop_eigenvalues,
            residual: g.riccati.residual,
        };
        let observer = BiasObserver::new(params.observer)?;
        Ok(Self {
            params,
            k,
            design,
            observer,
            comp_since: None,
            last_t: None,
            next_observer_t: 0.0,
            last_u: Vector3::zeros(),
            u_fb: SVector::zeros(),
            u_bc: Vector3::zeros(),
            u_ff: Vector3::zeros(),
            fade: 0.0,
            ff_on: false,
        })
    }

    /// The LQR design in use.
    pub fn design(&self) -> &FreyjaDesign {
        &self.design
    }

    /// The parameters.
    pub fn params(&self) -> &FreyjaParams {
        &self.params
    }

    /// The bias observer.
    pub fn observer(&self) -> &BiasObserver {
        &self.observer
    }

    /// Switch bias compensation on or off from the next update on (replaces the schedule).
    pub fn set_bias_compensation(&mut self, on: bool) {
        self.params.bias_compensation = Switch::constant(on);
    }

    /// Switch the acceleration feedforward on or off from the next update on (replaces the
    /// schedule).
    pub fn set_feedforward(&mut self, on: bool) {
        self.params.feedforward = Switch::constant(on);
    }

    /// The observer at time `t`: the mean over the interval with the command that was applied,
    /// the covariance and the measurement once per observer period; started at the first call.
    fn step_observer(&mut self, t: f64, x: &RigidBodyState) {
        let period = self.params.observer.period;
        match self.last_t {
            Some(t0) if self.observer.is_initialised() => {
                self.observer.propagate_mean(t - t0, &self.last_u);
                if t >= self.next_observer_t - 1e-9 {
                    self.observer.update(&x.p_w, &x.v_w);
                    self.next_observer_t += period;
                    if self.next_observer_t <= t {
                        // Updates slower than the observer period: one fusion per update.
                        self.next_observer_t = t + period;
                    }
                }
            }
            _ => {
                self.observer.initialise(&x.p_w, &x.v_w);
                self.next_observer_t = t + period;
            }
        }
    }

    /// The compensation's fade factor in the last update, in [0, 1].
    pub fn compensation_factor(&self) -> f64 {
        self.fade
    }
}

impl Controller for FreyjaController {
    type Reference = FlatReference;
    type Aux = ();
    type Output = AccelerationCmd;

    fn update(&mut self, t: f64, x: &RigidBodyState, _: &(), r: &FlatReference) -> AccelerationCmd {
        let comp_on = self.params.bias_compensation.at(t);
        if comp_on || self.params.observer_always_on {
            self.step_observer(t, x);
        } else if self.observer.is_initialised() {
            // As Freyja: the observer stops and forgets its biases when compensation goes off.
            self.observer.reset();
        }
        self.last_t = Some(t);

        // The heading in the convention of the inversion's desired attitude (not the Euler
        // yaw, which differs when tilted): the one the output holds.
        let psi = hitch_core::so3::heading(&x.q_wb);
        let mut e = SVector::<f64, 7>::zeros();
        e.fixed_rows_mut::<3>(0).copy_from(&(x.p_w - r.p));
        e.fixed_rows_mut::<3>(3).copy_from(&(x.v_w - r.v));
        e[6] = wrap(psi - r.yaw);
        self.u_fb = -(self.k * e);

        self.comp_since = match (comp_on, self.comp_since) {
            (true, None) => Some(t),
            (true, s) => s,
            (false, _) => None,
        };
        self.fade = match self.comp_since {
            None => 0.0,
            Some(_) if self.params.ramp_time <= 0.0 => 1.0,
            Some(t_on) => smoothstep((t - t_on) / self.params.ramp_time),
        };
        self.u_bc = -self.observer.bias() * self.fade;
        self.ff_on = self.params.feedforward.at(t);
        self.u_ff = if self.ff_on { r.a } else { Vector3::zeros() };

        let a_w = self.u_fb.fixed_rows::<3>(0).into_owned() + self.u_bc + self.u_ff;
        self.last_u = a_w;
        AccelerationCmd { a_w, yaw: psi, yaw_rate: self.u_fb[3] }
    }

    fn reset(&mut self) {
        self.observer.reset();
        self.comp_since = None;
        self.last_t = None;
        self.last_u = Vector3::zeros();
        self.fade = 0.0;
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        let b = self.observer.bias();
        d.values.extend_from_slice(&[
            ("bias_x_mps2", b.x),
            ("bias_y_mps2", b.y),
            ("bias_z_mps2", b.z),
            ("bias_std_mps2", self.observer.bias_std()),
            ("compensation_factor", self.fade),
            ("feedforward_on", if self.ff_on { 1.0 } else { 0.0 }),
            ("u_fb_norm_mps2", self.u_fb.fixed_rows::<3>(0).norm()),
            ("u_bc_norm_mps2", self.u_bc.norm()),
            ("u_ff_norm_mps2", self.u_ff.norm()),
        ]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_the_gain_freyja_ships() {
        // lqg_controller/src/lqr_control.cpp: K row 1 = [1.118, 0, 0, 1.4995, 0, 0, 0], from
        // MATLAB's lqr on the same Q, R. Closed form per axis: k_p = √(q_p/r),
        // k_v = √(2 k_p + q_v/r).
        let c = FreyjaController::new(FreyjaParams::default()).unwrap();
        let k = &c.design().k;
        assert!((k[(0, 0)] - 1.118).abs() < 5e-4 && (k[(0, 3)] - 1.4995).abs() < 5e-4);
        for (axis, (qp, qv)) in [(0, (1.0, 0.01)), (1, (1.0, 0.01)), (2, (8.0, 0.1))] {
            let kp = (qp / 0.8f64).sqrt();
            let kv = (2.0 * kp + qv / 0.8).sqrt();
            assert!((k[(axis, axis)] - kp).abs() < 1e-10, "{axis}");
            assert!((k[(axis, axis + 3)] - kv).abs() < 1e-10, "{axis}");
        }
        assert!((k[(3, 6)] - 1.0).abs() < 1e-10);
        assert!(c.design().residual < 1e-12);
        assert!(c.design().closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
    }

    #[test]
    fn discrete_gain_approaches_the_continuous_one_as_the_period_shrinks() {
        let kc = FreyjaController::new(FreyjaParams::default()).unwrap().design().k.clone();
        let mut last = f64::INFINITY;
        for h in [0.04, 0.02, 0.01, 0.005] {
            let p = FreyjaParams { design: LqrDesign::Discrete { period: h }, ..Default::default() };
            let kd = FreyjaController::new(p).unwrap().design().k.clone();
            let err = (&kd - &kc).norm() / kc.norm();
            assert!(err < last * 0.6, "h {h}: {err} after {last}");
            last = err;
        }
        assert!(last < 5e-3, "{last}");
    }

    /// The feedback-linearized plant `p̈ = u + b`, `ψ̇ = u₄` integrated exactly at 100 Hz.
    fn fly(c: &mut FreyjaController, b: Vector3<f64>, steps: usize) -> RigidBodyState {
        let mut x = RigidBodyState::at_rest(Vector3::new(1.0, -1.0, 2.0));
        let r = FlatReference::hover(Vector3::new(0.0, 0.0, 2.0), 0.3);
        let h = 0.01;
        for k in 0..steps {
            let u = c.update(k as f64 * h, &x, &(), &r);
            let a = u.a_w + b;
            x.p_w += x.v_w * h + a * (0.5 * h * h);
            x.v_w += a * h;
            x.q_wb = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, x.yaw() + u.yaw_rate * h);
        }
        x
    }

    #[test]
    fn compensation_removes_the_offset_a_constant_disturbance_causes() {
        let b = Vector3::new(0.6, -0.4, -0.8);
        let mut off = FreyjaController::new(FreyjaParams {
            bias_compensation: Switch::constant(false),
            observer_always_on: true,
            ..Default::default()
        })
        .unwrap();
        let x_off = fly(&mut off, b, 3000);
        // Without compensation the LQR settles at the static offset e = b / k_p per axis.
        let kp = Vector3::new(1.0 / 0.8f64, 1.0 / 0.8, 8.0 / 0.8).map(f64::sqrt);
        let e_off = x_off.p_w - Vector3::new(0.0, 0.0, 2.0);
        assert!((e_off - b.component_div(&kp)).norm() < 1e-6, "{e_off:?}");
        // The observer (kept running) still estimates it.
        assert!((off.observer().bias() - b).norm() < 1e-6);
        let mut on = FreyjaController::new(FreyjaParams::default()).unwrap();
        let x_on = fly(&mut on, b, 3000);
        assert!((x_on.p_w - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-6);
        assert!((x_on.yaw() - 0.3).abs() < 1e-6);
        assert!((on.compensation_factor() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn switching_on_mid_flight_fades_in() {
        let p = FreyjaParams { bias_compensation: Switch::on_from(10.0), ..Default::default() };
        let mut c = FreyjaController::new(p.clone()).unwrap();
        let _ = fly(&mut c, Vector3::new(0.5, 0.0, 0.0), 1000);
        // Before activation the observer is idle (as in Freyja).
        assert!(!c.observer().is_initialised() && c.compensation_factor() == 0.0);
        let mut c = FreyjaController::new(p.clone()).unwrap();
        let _ = fly(&mut c, Vector3::new(0.5, 0.0, 0.0), 1076);
        // 0.75 s after 10 s, half the 1.5 s ramp: smoothstep(0.5) = 0.5.
        assert!((c.compensation_factor() - 0.5).abs() < 1e-9, "{}", c.compensation_factor());
        // Started at 10 s, the observer is within 10 % of the disturbance 2 s later (the
        // paper: "converges to its steady value within 2 s of activation").
        let mut c = FreyjaController::new(p.clone()).unwrap();
        let _ = fly(&mut c, Vector3::new(0.5, 0.0, 0.0), 1201);
        assert!((c.observer().bias().x - 0.5).abs() < 0.05, "{:?}", c.observer().bias());
        // Kept running, it is converged at activation.
        let mut c = FreyjaController::new(FreyjaParams { observer_always_on: true, ..p }).unwrap();
        let _ = fly(&mut c, Vector3::new(0.5, 0.0, 0.0), 1001);
        let mut d = Diagnostics::default();
        c.diagnostics(&mut d);
        assert!((d.value("bias_x_mps2").unwrap() - 0.5).abs() < 1e-3);
    }

    #[test]
    fn bad_weights_are_clear_errors() {
        let e = FreyjaController::new(FreyjaParams { r: [0.8, 0.0, 0.8, 1.0], ..Default::default() })
            .unwrap_err()
            .to_string();
        assert!(e.contains("r[1]") && e.contains("R ≻ 0"), "{e}");
        let e = FreyjaController::new(FreyjaParams {
            q: [1.0, 1.0, -8.0, 0.0, 0.0, 0.0, 1.0],
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("q[2]"), "{e}");
        // Q = 0 on the heading: its mode (an integrator, on the imaginary axis) is unobservable.
        let e = FreyjaController::new(FreyjaParams {
            q: [1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 0.0],
            ..Default::default()
        })
        .unwrap_err();
        assert!(matches!(e, FreyjaError::Riccati(RiccatiError::NoStabilizingSolution { .. })), "{e}");
        let mut p = FreyjaParams::default();
        p.observer.measurement_noise[0] = -1.0;
        let e = FreyjaController::new(p).unwrap_err().to_string();
        assert!(e.contains("observer.measurement_noise[0]"), "{e}");
        let p = FreyjaParams {
            bias_compensation: Switch { initial: false, changes: vec![(5.0, true), (2.0, false)] },
            ..Default::default()
        };
        assert!(FreyjaController::new(p).unwrap_err().to_string().contains("bias_compensation[1]"));
    }
}
