//! The disturbance (bias) observer of Freyja's LQG controller: a discrete Kalman filter on the
//! feedback-linearized translational model augmented with three disturbance accelerations.
//!
//! Model (Freyja, Kulkarni et al., eqs. (6)–(7), written in ENU): per axis the state is
//! `[p, v, b]` with `ṗ = v`, `v̇ = u + b`, `ḃ = 0`, where `u` is the commanded acceleration and
//! `b` everything the feedback-linearized model leaves out — aerodynamic drag, wind, a wrong
//! model mass (the thrust is `m_model (u + g)`, so a mass error shows up as a vertical
//! acceleration `(m_model/m − 1)(u + g)`), a payload. Exact zero-order-hold discretisation over
//! the observer period `h`:
//!
//! ```text
//! F = [[1, h, h²/2], [0, 1, h], [0, 0, 1]],   G = [h²/2, h, 0]ᵀ,   H = [[1, 0, 0], [0, 1, 0]]
//! ```
//!
//! (`F` composes exactly, `F(a) F(b) = F(a + b)`, so the mean is propagated at every control
//! update with the command that was applied, and the covariance once per observer period.)
//! The measurement is the position and velocity of the state estimate the controller sees.
//!
//! Because `F`, `G`, `H`, the process and measurement noise and the initial covariance are the
//! same for the three axes and decoupled between them, the 9-state filter of the paper splits
//! exactly into three 3-state filters that share one 3 × 3 covariance; this module keeps one
//! covariance and a 3 × 3 state (one column per axis). The unit test
//! `matches_the_nine_state_filter` checks it against the 9-state filter written out.
//!
//! Tuning ([`BiasObserverParams::freyja`]): the values the open-source Freyja ships
//! (`lqg_controller/src/bias_estimator.cpp`, github.com/unl-nimbus-lab/Freyja): process noise
//! covariance per step 0.1 (position), 0.2 (velocity), 0.8 (bias); measurement noise
//! covariance 0.2 (position), 0.3 (velocity); biases clamped to ±(2, 2, 3) m/s²; 50 Hz
//! (`estimator_rate` in its launch file). Covariance updates are in Joseph form, kept symmetric.

use hitch_core::ParamError;
use hitch_core::error::{check_positive, check_vec3};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, RowVector3, Vector3};

/// Tuning of [`BiasObserver`]; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasObserverParams {
    /// Observer period (s): the covariance is propagated and the measurement fused once per
    /// period.
    pub period: f64,
    /// Process-noise covariance per observer step for `[p, v, b]` (m², (m/s)², (m/s²)²), the
    /// same on each axis.
    pub process_noise: [f64; 3],
    /// Measurement-noise covariance for `[p, v]` (m², (m/s)²).
    pub measurement_noise: [f64; 2],
    /// Clamp of the estimated bias per world axis (m/s²), each > 0.
    pub bias_limit: Vector3<f64>,
    /// Initial variance of every state (Freyja: 1).
    pub initial_variance: f64,
}

impl BiasObserverParams {
    /// The defaults of the open-source Freyja; see the module docs.
    pub fn freyja() -> Self {
        Self {
            period: 0.02,
            process_noise: [0.1, 0.2, 0.8],
            measurement_noise: [0.2, 0.3],
            bias_limit: Vector3::new(2.0, 2.0, 3.0),
            initial_variance: 1.0,
        }
    }

    /// Check the fields; errors name them (`period`, `process_noise[2]`, ...).
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("period", self.period)?;
        for (i, q) in self.process_noise.iter().enumerate() {
            if !(q.is_finite() && *q >= 0.0) {
                return Err(ParamError::new(format!("process_noise[{i}]"), *q, "finite and >= 0"));
            }
        }
        if self.process_noise[2] <= 0.0 {
            return Err(ParamError::new(
                "process_noise[2]",
                self.process_noise[2],
                "> 0 (a bias with no process noise is never re-estimated)",
            ));
        }
        for (i, r) in self.measurement_noise.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0) {
                return Err(ParamError::new(
                    format!("measurement_noise[{i}]"),
                    *r,
                    "finite and > 0 (a covariance)",
                ));
            }
        }
        check_vec3("bias_limit", &self.bias_limit, true)?;
        check_positive("initial_variance", self.initial_variance)?;
        Ok(())
    }
}

impl Default for BiasObserverParams {
    fn default() -> Self {
        Self::freyja()
    }
}

/// The discrete transition `F(h)` and input column `G(h)` of one axis.
fn transition(h: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let h2 = 0.5 * h * h;
    (Matrix3::new(1.0, h, h2, 0.0, 1.0, h, 0.0, 0.0, 1.0), Vector3::new(h2, h, 0.0))
}

/// The bias observer; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasObserver {
    params: BiasObserverParams,
    /// Column `j` is axis `j`'s `[p, v, b]`.
    x: Matrix3<f64>,
    /// Covariance of one axis's `[p, v, b]`, shared by the three axes.
    cov: Matrix3<f64>,
    f: Matrix3<f64>,
    qd: Matrix3<f64>,
    r: Matrix2<f64>,
    initialised: bool,
    updates: u64,
}

impl BiasObserver {
    /// An observer with `params`; validated.
    pub fn new(params: BiasObserverParams) -> Result<Self, ParamError> {
        params.validate()?;
        let (f, _) = transition(params.period);
        let [qp, qv, qb] = params.process_noise;
        let [rp, rv] = params.measurement_noise;
        Ok(Self {
            params,
            x: Matrix3::zeros(),
            cov: Matrix3::identity() * params.initial_variance,
            f,
            qd: Matrix3::from_diagonal(&Vector3::new(qp, qv, qb)),
            r: Matrix2::new(rp, 0.0, 0.0, rv),
            initialised: false,
            updates: 0,
        })
    }

    /// Its tuning.
    pub fn params(&self) -> &BiasObserverParams {
        &self.params
    }

    /// Start from a measured position and velocity with zero bias and the initial covariance.
    pub fn initialise(&mut self, p: &Vector3<f64>, v: &Vector3<f64>) {
        self.x.set_row(0, &p.transpose());
        self.x.set_row(1, &v.transpose());
        self.x.set_row(2, &RowVector3::zeros());
        self.cov = Matrix3::identity() * self.params.initial_variance;
        self.initialised = true;
    }

    /// Whether [`BiasObserver::initialise`] (or a first [`BiasObserver::update`]) has run.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// Propagate the mean over `h` seconds with the commanded acceleration `u` (world frame,
    /// gravity not included) held over the interval: exact for the model.
    pub fn propagate_mean(&mut self, h: f64, u: &Vector3<f64>) {
        if h <= 0.0 || !self.initialised {
            return;
        }
        let (f, g) = transition(h);
        self.x = f * self.x + g * u.transpose();
        self.clamp();
    }

    /// One observer period's covariance propagation `P ← F P Fᵀ + Q`, then the Kalman update
    /// with the measured position and velocity (Joseph form). The first call initialises.
    pub fn update(&mut self, p: &Vector3<f64>, v: &Vector3<f64>) {
        if !self.initialised {
            self.initialise(p, v);
            return;
        }
        self.cov = self.f * self.cov * self.f.transpose() + self.qd;
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let s = h * self.cov * h.transpose() + self.r;
        let Some(s_inv) = s.try_inverse() else { return };
        let k: Matrix3x2<f64> = self.cov * h.transpose() * s_inv;
        // Innovation per axis: rows p, v; one column per axis.
        let mut z = Matrix2x3::zeros();
        z.set_row(0, &(p.transpose() - self.x.row(0)));
        z.set_row(1, &(v.transpose() - self.x.row(1)));
        self.x += k * z;
        let ikh = Matrix3::identity() - k * h;
        let c = ikh * self.cov * ikh.transpose() + k * self.r * k.transpose();
        self.cov = (c + c.transpose()) * 0.5;
        self.clamp();
        self.updates += 1;
    }

    fn clamp(&mut self) {
        for j in 0..3 {
            let l = self.params.bias_limit[j];
            self.x[(2, j)] = self.x[(2, j)].clamp(-l, l);
        }
    }

    /// The estimated disturbance acceleration `b` (world frame, m/s²).
    pub fn bias(&self) -> Vector3<f64> {
        self.x.row(2).transpose()
    }

    /// The estimated position and velocity.
    pub fn position_velocity(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.x.row(0).transpose(), self.x.row(1).transpose())
    }

    /// Standard deviation of each axis's bias estimate (m/s²).
    pub fn bias_std(&self) -> f64 {
        self.cov[(2, 2)].sqrt()
    }

    /// The shared per-axis covariance of `[p, v, b]`.
    pub fn covariance(&self) -> &Matrix3<f64> {
        &self.cov
    }

    /// Measurement updates so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Forget everything (a new run).
    pub fn reset(&mut self) {
        self.x = Matrix3::zeros();
        self.cov = Matrix3::identity() * self.params.initial_variance;
        self.initialised = false;
        self.updates = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{SMatrix, SVector};

    /// Double integrator with a constant disturbance `b`, commanded `u`, exact integration.
    fn truth(p: &mut Vector3<f64>, v: &mut Vector3<f64>, u: &Vector3<f64>, b: &Vector3<f64>, h: f64) {
        let a = u + b;
        *p += *v * h + a * (0.5 * h * h);
        *v += a * h;
    }

    #[test]
    fn converges_to_a_constant_injected_acceleration() {
        let mut obs = BiasObserver::new(BiasObserverParams::freyja()).unwrap();
        let b = Vector3::new(0.6, -0.3, 0.8);
        let (mut p, mut v) = (Vector3::new(1.0, 2.0, 3.0), Vector3::zeros());
        let h = 0.02;
        obs.update(&p, &v);
        for k in 0..500 {
            // A command that cancels part of the disturbance and moves the vehicle around.
            let u = Vector3::new((k as f64 * 0.05).sin(), 0.2, -0.5);
            truth(&mut p, &mut v, &u, &b, h);
            obs.propagate_mean(h, &u);
            obs.update(&p, &v);
        }
        assert!((obs.bias() - b).norm() < 1e-8, "bias {:?}", obs.bias());
    }

    #[test]
    fn bias_is_clamped() {
        let mut obs = BiasObserver::new(BiasObserverParams::freyja()).unwrap();
        let b = Vector3::new(5.0, -5.0, -9.0);
        let (mut p, mut v) = (Vector3::zeros(), Vector3::zeros());
        obs.update(&p, &v);
        for _ in 0..200 {
            truth(&mut p, &mut v, &Vector3::zeros(), &b, 0.02);
            obs.propagate_mean(0.02, &Vector3::zeros());
            obs.update(&p, &v);
        }
        assert_eq!(obs.bias(), Vector3::new(2.0, -2.0, -3.0));
    }

    #[test]
    fn matches_the_nine_state_filter() {
        // The paper's 9-state filter (eqs. (6)-(7), discretised), written out with 9x9 matrices.
        let prm = BiasObserverParams::freyja();
        let h = prm.period;
        let mut a = SMatrix::<f64, 9, 9>::identity();
        let mut bm = SMatrix::<f64, 9, 3>::zeros();
        for i in 0..3 {
            a[(i, 3 + i)] = h;
            a[(i, 6 + i)] = 0.5 * h * h;
            a[(3 + i, 6 + i)] = h;
            bm[(i, i)] = 0.5 * h * h;
            bm[(3 + i, i)] = h;
        }
        let mut q = SMatrix::<f64, 9, 9>::zeros();
        let mut c = SMatrix::<f64, 6, 9>::zeros();
        let mut r = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..3 {
            q[(i, i)] = 0.1;
            q[(3 + i, 3 + i)] = 0.2;
            q[(6 + i, 6 + i)] = 0.8;
            c[(i, i)] = 1.0;
            c[(3 + i, 3 + i)] = 1.0;
            r[(i, i)] = 0.2;
            r[(3 + i, 3 + i)] = 0.3;
        }
        let mut x = SVector::<f64, 9>::zeros();
        let mut pc = SMatrix::<f64, 9, 9>::identity();
        let mut obs = BiasObserver::new(prm).unwrap();
        obs.initialise(&Vector3::zeros(), &Vector3::zeros());
        let b = Vector3::new(0.2, -0.1, 0.4);
        let (mut p, mut v) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..50 {
            let u = Vector3::new(0.3 * (k as f64 * 0.3).cos(), -0.2, 0.1);
            truth(&mut p, &mut v, &u, &b, h);
            x = a * x + bm * u;
            pc = a * pc * a.transpose() + q;
            let z = SVector::<f64, 6>::from_iterator(p.iter().chain(v.iter()).copied());
            let s = c * pc * c.transpose() + r;
            let k9 = pc * c.transpose() * s.try_inverse().unwrap();
            x += k9 * (z - c * x);
            let ikc = SMatrix::<f64, 9, 9>::identity() - k9 * c;
            pc = ikc * pc * ikc.transpose() + k9 * r * k9.transpose();
            obs.propagate_mean(h, &u);
            obs.update(&p, &v);
            let (pe, ve) = obs.position_velocity();
            for i in 0..3 {
                assert!((pe[i] - x[i]).abs() < 1e-12);
                assert!((ve[i] - x[3 + i]).abs() < 1e-12);
                assert!((obs.bias()[i] - x[6 + i]).abs() < 1e-12);
                assert!((obs.covariance()[(2, 2)] - pc[(6 + i, 6 + i)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bad_tuning_is_rejected_by_name() {
        let mut p = BiasObserverParams::freyja();
        p.measurement_noise[1] = -0.3;
        let e = BiasObserver::new(p).unwrap_err().to_string();
        assert!(e.contains("measurement_noise[1]") && e.contains("-0.3"), "{e}");
        let mut p = BiasObserverParams::freyja();
        p.process_noise[2] = 0.0;
        assert!(BiasObserver::new(p).unwrap_err().to_string().contains("process_noise[2]"));
        let mut p = BiasObserverParams::freyja();
        p.period = 0.0;
        assert!(BiasObserver::new(p).unwrap_err().to_string().contains("period"));
    }
}
