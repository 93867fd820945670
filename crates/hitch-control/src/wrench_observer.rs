//! A momentum-based observer of the external wrench on a multirotor (the generalised-momentum
//! observer of De Luca & Mattone, ICRA 2005, in the form Ruggiero, Cacace, Sadeghian & Lippiello
//! give for aerial vehicles, ICUAS 2014): from the vehicle's state and the thrust and torque it
//! was commanded, no force sensor.
//!
//! With `p = m v` (world) and `L = J ω` (body), Newton and Euler read `ṗ = f R e₃ − m g e₃ + F`,
//! `L̇ = τ − ω × J ω + T`, with the unknown external force `F` and torque `T`. The residuals
//!
//! ```text
//! r_F = K_F ( p(t) − p(0) − ∫₀ᵗ (f R e₃ − m g e₃ + r_F) ds )
//! r_T = K_T ( L(t) − L(0) − ∫₀ᵗ (τ − ω × J ω + r_T) ds )
//! ```
//!
//! obey `ṙ_F = K_F (F − r_F)` and `ṙ_T = K_T (T − r_T)`: each is a first-order filter of the
//! true external wrench with time constant `1/K`, whatever the motion. (Discretised here with the
//! command held over each update and the attitude and rate averaged over its ends; the thrust
//! the rotors give lags the command by the motors' time constant, which the estimate sees as a
//! brief error.)

use crate::model::VehicleModel;
use hitch_core::error::check_positive;
use hitch_core::{ParamError, RigidBodyState, ThrustTorqueCmd};
use nalgebra::Vector3;

/// The observer; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumObserver {
    /// The vehicle model (mass, inertia, gravity).
    pub model: VehicleModel,
    /// Force gain `K_F` (1/s).
    pub k_force: f64,
    /// Torque gain `K_T` (1/s).
    pub k_torque: f64,
    p0: Option<(Vector3<f64>, Vector3<f64>)>,
    int_f: Vector3<f64>,
    int_t: Vector3<f64>,
    r_f: Vector3<f64>,
    r_t: Vector3<f64>,
    last: Option<(f64, ThrustTorqueCmd, RigidBodyState)>,
}

impl MomentumObserver {
    /// An observer with gains `k_force`, `k_torque` (1/s).
    pub fn new(model: VehicleModel, k_force: f64, k_torque: f64) -> Result<Self, ParamError> {
        check_positive("k_force", k_force)?;
        check_positive("k_torque", k_torque)?;
        Ok(Self {
            model,
            k_force,
            k_torque,
            p0: None,
            int_f: Vector3::zeros(),
            int_t: Vector3::zeros(),
            r_f: Vector3::zeros(),
            r_t: Vector3::zeros(),
            last: None,
        })
    }

    /// Update at time `t` with the vehicle's state `x` (integrating the command recorded by
    /// [`Self::commanded`] over the interval since); the estimated external force (N, world) and
    /// torque (N·m, body).
    pub fn observe(&mut self, t: f64, x: &RigidBodyState) -> (Vector3<f64>, Vector3<f64>) {
        let m = self.model.mass;
        let j = self.model.inertia;
        let p = x.v_w * m;
        let l = j * x.w_b;
        let (p0, l0) = *self.p0.get_or_insert((p, l));
        if let Some((t0, u, x0)) = self.last {
            let dt = (t - t0).max(0.0);
            // The command held over the last interval, with the attitude and rate averaged over
            // its ends (the trapezoidal rule: the body turns during the interval).
            let e3 = Vector3::new(0.0, 0.0, u.thrust);
            let f = (x0.q_wb * e3 + x.q_wb * e3) * 0.5 - Vector3::new(0.0, 0.0, m * self.model.gravity);
            let gyro = |w: &Vector3<f64>| w.cross(&(j * w));
            let tau = u.torque_b - (gyro(&x0.w_b) + gyro(&x.w_b)) * 0.5;
            self.int_f += (f + self.r_f) * dt;
            self.int_t += (tau + self.r_t) * dt;
            self.r_f = (p - p0 - self.int_f) * self.k_force;
            self.r_t = (l - l0 - self.int_t) * self.k_torque;
        }
        self.last = Some((t, self.last.map_or(ThrustTorqueCmd::default(), |l| l.1), *x));
        (self.r_f, self.r_t)
    }

    /// Record `cmd`, commanded at time `t` (after [`Self::observe`] at the same time), as the
    /// command acting until the next observation.
    pub fn commanded(&mut self, t: f64, x: &RigidBodyState, cmd: &ThrustTorqueCmd) {
        self.last = Some((t, *cmd, *x));
    }

    /// The last estimate: external force (N, world) and torque (N·m, body).
    pub fn estimate(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.r_f, self.r_t)
    }

    /// Forget everything (a new run).
    pub fn reset(&mut self) {
        self.p0 = None;
        self.int_f = Vector3::zeros();
        self.int_t = Vector3::zeros();
        self.r_f = Vector3::zeros();
        self.r_t = Vector3::zeros();
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use hitch_core::integrate::rk4_step;
    use nalgebra::UnitQuaternion;

    /// A rigid body under a commanded thrust and torque and a constant external wrench,
    /// integrated at 1 kHz; the observer runs at 100 Hz.
    fn observe(
        k: f64,
        f_ext: Vector3<f64>,
        t_ext: Vector3<f64>,
        seconds: f64,
    ) -> Vec<(f64, Vector3<f64>, Vector3<f64>)> {
        let model = VehicleModel::new(1.05, Vector3::new(0.025, 0.025, 0.03)).unwrap();
        let mut obs = MomentumObserver::new(model, k, k).unwrap();
        let mut x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
        x.q_wb = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3);
        x.w_b = Vector3::new(0.2, -0.1, 0.3);
        let j = model.inertia;
        let mut out = Vec::new();
        let h = 1e-3;
        let mut cmd = ThrustTorqueCmd::default();
        for k_step in 0..(seconds / h) as usize {
            let t = k_step as f64 * h;
            if k_step % 10 == 0 {
                // A command that changes with the state (so the body moves): thrust near the
                // weight, a damping torque.
                cmd = ThrustTorqueCmd {
                    thrust: 1.05 * 9.80665 + 0.5 * (3.0 * t).sin(),
                    torque_b: -x.w_b * 0.02,
                };
                let (f, tq) = obs.observe(t, &x);
                obs.commanded(t, &x, &cmd);
                out.push((t, f, tq));
            }
            let c = cmd;
            x = rk4_step(t, &x, h, |_, s| {
                let a = s.q_wb * Vector3::new(0.0, 0.0, c.thrust / 1.05) - Vector3::new(0.0, 0.0, 9.80665)
                    + f_ext / 1.05;
                let wd = j.try_inverse().unwrap() * (c.torque_b - s.w_b.cross(&(j * s.w_b)) + t_ext);
                RigidBodyState::tangent(&s.v_w, &a, &s.w_b, &wd)
            });
        }
        out
    }

    #[test]
    fn the_estimate_converges_to_a_constant_wrench_at_the_designed_rate() {
        let (f, tq) = (Vector3::new(1.5, -0.5, 0.8), Vector3::new(0.02, -0.01, 0.005));
        let k = 5.0;
        let out = observe(k, f, tq, 3.0);
        // After 3 time constants the error is e^-3 of the wrench; after 15, nothing.
        for (t, fh, th) in &out {
            let expect = 1.0 - (-k * t).exp();
            if *t > 0.1 {
                // First order at the designed rate, to the discretisation's 10 ms.
                assert!((fh - f * expect).norm() < 0.03 * f.norm(), "t {t}: {fh:?} vs {:?}", f * expect);
                assert!((th - tq * expect).norm() < 0.03 * tq.norm(), "t {t}: {th:?}");
            }
        }
        let (_, fh, th) = out.last().unwrap();
        assert_relative_eq!(*fh, f, epsilon = 1e-3);
        assert_relative_eq!(*th, tq, epsilon = 1e-4);
    }

    #[test]
    fn without_an_external_wrench_the_estimate_stays_near_zero() {
        let out = observe(5.0, Vector3::zeros(), Vector3::zeros(), 3.0);
        let worst = out.iter().map(|(_, f, _)| f.norm()).fold(0.0, f64::max);
        // The held command misses the attitude's turn within each 10 ms: a small residual.
        assert!(worst < 0.02, "{worst} N from nothing");
    }
}
