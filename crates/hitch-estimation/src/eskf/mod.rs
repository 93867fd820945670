//! Error-state extended Kalman filter for IMU + GNSS (RTK or standard) + motion capture +
//! heading.
//!
//! Nominal state `x̂ = (p, v, q, b_a, b_g)`: position and velocity in the world frame (ENU),
//! attitude body → world, accelerometer and gyroscope biases. Error state (15):
//! `δx = [δp, δv, δθ, δb_a, δb_g]` with the truth `p = p̂ + δp`, `v = v̂ + δv`,
//! `R = R̂ Exp(δθ)` (body-frame, "local" attitude error — the convention of
//! [`hitch_core::estimate`]), `b = b̂ + δb` (Solà, *Quaternion kinematics for the error-state
//! Kalman filter*, 2017, §5 and §7 for this local form).
//!
//! **Propagation**, per IMU sample, from the previous sample (`f₀`, `ω₀`) to the current one
//! (`f₁`, `ω₁`) over `h`, with `f̃ᵢ = fᵢ − b̂_a`, `ω̃ = (ω₀ + ω₁)/2 − b̂_g`, `E = Exp(ω̃h)`:
//! `R' = R E`, the world-frame acceleration averaged over the interval's two ends
//! `ā = ½(R f̃₀ + R' f̃₁) − g e₃`, `v' = v + ā h`, `p' = p + v h + ā h²/2`. Rotating each
//! sample with the attitude it was taken at makes the map second-order accurate; holding the
//! start attitude over the interval (as a first version did) errs by `½ (ω h) × f` per step,
//! 0.025 m/s² at 1 rad/s and 200 Hz: enough to make the filter measurably overconfident in
//! manoeuvres (the `estimation.ekf_consistency` case showed it). The transition of the error is
//! the exact first-order Jacobian of that discrete map (checked against finite differences in
//! a test), with `A = −(h/2) R([f̃₀]× + [E f̃₁]×)`, `B = −(h/2) R (I + E)`,
//! `G = (h²/2) R E [f̃₁]× J_r(ω̃h)`:
//!
//! ```text
//!        δp   δv    δθ        δb_a      δb_g
//! δp  [  I    I h   A h/2     B h/2     G h/2       ]
//! δv  [  0    I     A         B         G           ]
//! δθ  [  0    0     Eᵀ        0         −J_r(ω̃h) h ]
//! δb  [  0    0     0         I         0           ]   (both biases)
//! ```
//!
//! with process noise `σ_a² h` (velocity), `σ_g² h` (attitude), `σ_ba² h`, `σ_bg² h` (the IMU's
//! noise densities and bias random walks, as in a Kalibr configuration). `Φ P Φᵀ` is applied by
//! 3 × 3 blocks in place (the transition's zero and identity blocks are never multiplied, the
//! unchanged bias block never touched): about 1100 multiply-adds, a sixth of a dense product.
//!
//! **Updates**, each `z = h(x) + n`, residual `r = z ⊖ h(x̂)`, Jacobian `H = ∂h/∂δx`:
//! - GNSS position of the antenna at `l` (body): `h = p + R l`, `H = [I, 0, −R[l]×, 0, 0]`,
//!   with the receiver's reported accuracy (or the configured σ when it reports none); GNSS
//!   velocity `h = v + R (ω̃ × l)`, `H_v = [0, I, −R[ω̃ × l]×, 0, R[l]×]`;
//! - motion-capture pose: position `H = [I, 0, 0, 0, 0]`, attitude `r = Log(R̂ᵀ R_m)`,
//!   `H = [0, 0, I, 0, 0]`;
//! - heading `ψ = atan2(R₁₀, R₀₀)`, residual wrapped to (−π, π],
//!   `H_θ = [0, R₁₀R₀₂ − R₀₀R₁₂, R₀₀R₁₁ − R₁₀R₀₁] / (R₀₀² + R₁₀²)`.
//!
//! Each update is gated on the Mahalanobis distance `rᵀ S⁻¹ r` against the chi-square quantile
//! of `gate_probability` for the measurement's dimension ([`crate::chi2`]); a rejected
//! measurement is counted ([`EskfCounters`]) and marks the health degraded. The covariance
//! update is Joseph's `(I − KH) P (I − KH)ᵀ + K R Kᵀ` for the gain actually used: with
//! `U = PHᵀ` and `G` the computed `S⁻¹` (`K = U G`) it equals `P − U C Uᵀ`,
//! `C = G + Gᵀ − G S Gᵀ`, formed in the measurement space (an error `E` in `G` leaves
//! `C = S⁻¹ − E S Eᵀ`: second order, where the "standard" `(I − KH) P` takes it to first
//! order); evaluated on the upper triangle and mirrored, so it is symmetric by construction.
//! It costs a fifth of the factored product `L P Lᵀ`; unlike that product it is not positive
//! semidefinite by construction in floating point, which the health check watches;
//! the error is injected into the nominal state and reset (the reset Jacobian's `δθ/2` term is
//! second order and left out, as is usual).
//!
//! **Latency**: every propagation keeps a snapshot (time, nominal state, covariance, the IMU
//! sample that ended it) for `history` seconds. A measurement taken at `t_m` earlier than the
//! filter time is fused at `t_m` — the filter goes back to the last snapshot at or before
//! `t_m`, propagates the fraction of the interval to `t_m`, fuses, and re-propagates with the
//! stored IMU samples to the present. A measurement older than the history is dropped and
//! counted.
//!
//! **Health**: `Failed` when the state or covariance is not finite or a variance is not
//! positive; `Degraded` while the last GNSS measurement was rejected or no aiding measurement
//! has been fused for `aiding_timeout` seconds; `Ok` otherwise.
//!
//! One filter in three files: this one (state, propagation, latency, health), `update` (the
//! gated Joseph update and the measurement models), `tests`.

use crate::chi2;
use hitch_core::so3::{self, hat};
use hitch_core::{
    ErrorCovariance, Estimator, GRAVITY, Health, ImuSample, Measurement, ParamError, RigidBodyState,
};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

mod update;

/// 15 × 15 error covariance.
pub type Cov15 = SMatrix<f64, 15, 15>;

/// Tuning of [`Eskf`]: the IMU's noise (as the sensor's datasheet or Kalibr configuration gives
/// it), the aiding sensors' noise, the gate and the history kept for late measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EskfParams {
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Accelerometer white-noise density (m/s²/√Hz).
    pub accel_noise_density: f64,
    /// Gyroscope white-noise density (rad/s/√Hz).
    pub gyro_noise_density: f64,
    /// Accelerometer bias random walk (m/s³/√Hz).
    pub accel_bias_random_walk: f64,
    /// Gyroscope bias random walk (rad/s²/√Hz).
    pub gyro_bias_random_walk: f64,
    /// GNSS horizontal σ (m) used when a fix reports no accuracy.
    pub gnss_horizontal_std: f64,
    /// GNSS vertical σ (m), likewise.
    pub gnss_vertical_std: f64,
    /// GNSS velocity σ (m/s), likewise.
    pub gnss_velocity_std: f64,
    /// GNSS antenna position in the body frame (m).
    pub gnss_lever_arm_b: Vector3<f64>,
    /// Motion-capture position σ (m).
    pub mocap_position_std: f64,
    /// Motion-capture attitude σ per axis (rad).
    pub mocap_attitude_std: f64,
    /// Heading σ (rad).
    pub heading_std: f64,
    /// Probability of the chi-square innovation gate, in (0, 1); `None`: no gate.
    pub gate_probability: Option<f64>,
    /// History kept for late measurements (s).
    pub history: f64,
    /// Aiding silence after which the health is degraded (s).
    pub aiding_timeout: f64,
    /// Initial σ of `[δp, δv, δθ, δb_a, δb_g]` (m, m/s, rad, m/s², rad/s).
    pub initial_std: [f64; 5],
}

impl Default for EskfParams {
    /// A consumer MEMS IMU (the `ImuParams::consumer_mems` densities of `hitch-sim`) and an
    /// RTK-fixed receiver (2 cm / 3 cm, 0.05 m/s), gate at 99.9 %, 0.5 s of history.
    fn default() -> Self {
        Self {
            gravity: GRAVITY,
            accel_noise_density: 1.0e-3,
            gyro_noise_density: 7.0e-5,
            accel_bias_random_walk: 4.0e-5,
            gyro_bias_random_walk: 4.0e-6,
            gnss_horizontal_std: 0.02,
            gnss_vertical_std: 0.03,
            gnss_velocity_std: 0.05,
            gnss_lever_arm_b: Vector3::zeros(),
            mocap_position_std: 1e-3,
            mocap_attitude_std: 5e-4,
            heading_std: 0.05,
            gate_probability: Some(0.999),
            history: 0.5,
            aiding_timeout: 1.0,
            initial_std: [0.05, 0.05, 0.02, 0.05, 0.005],
        }
    }
}

impl EskfParams {
    /// Check the fields; errors name them.
    pub fn validate(&self) -> Result<(), ParamError> {
        use hitch_core::error::{check_non_negative, check_positive, check_vec3};
        check_positive("gravity", self.gravity)?;
        check_non_negative("accel_noise_density", self.accel_noise_density)?;
        check_non_negative("gyro_noise_density", self.gyro_noise_density)?;
        check_non_negative("accel_bias_random_walk", self.accel_bias_random_walk)?;
        check_non_negative("gyro_bias_random_walk", self.gyro_bias_random_walk)?;
        check_positive("gnss_horizontal_std", self.gnss_horizontal_std)?;
        check_positive("gnss_vertical_std", self.gnss_vertical_std)?;
        check_positive("gnss_velocity_std", self.gnss_velocity_std)?;
        check_vec3("gnss_lever_arm", &self.gnss_lever_arm_b, false)?;
        check_positive("mocap_position_std", self.mocap_position_std)?;
        check_positive("mocap_attitude_std", self.mocap_attitude_std)?;
        check_positive("heading_std", self.heading_std)?;
        if let Some(p) = self.gate_probability
            && !(p > 0.0 && p < 1.0)
        {
            return Err(ParamError::new("gate_probability", p, "a probability in (0, 1)"));
        }
        check_non_negative("history", self.history)?;
        check_positive("aiding_timeout", self.aiding_timeout)?;
        for (i, s) in self.initial_std.iter().enumerate() {
            check_positive(&format!("initial_std[{i}]"), *s)?;
        }
        Ok(())
    }
}

/// The nominal state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nominal {
    /// Position (m), world.
    pub p: Vector3<f64>,
    /// Velocity (m/s), world.
    pub v: Vector3<f64>,
    /// Attitude, body → world.
    pub q: UnitQuaternion<f64>,
    /// Accelerometer bias (m/s²).
    pub b_a: Vector3<f64>,
    /// Gyroscope bias (rad/s).
    pub b_g: Vector3<f64>,
}

impl Nominal {
    /// `x ⊕ δx`.
    pub fn plus(&self, d: &SVector<f64, 15>) -> Self {
        let v3 = |i: usize| Vector3::new(d[i], d[i + 1], d[i + 2]);
        Self {
            p: self.p + v3(0),
            v: self.v + v3(3),
            q: so3::compose(&self.q, &v3(6)),
            b_a: self.b_a + v3(9),
            b_g: self.b_g + v3(12),
        }
    }
    /// `y ⊖ x`: the error that takes `x` to `y`.
    pub fn minus(y: &Self, x: &Self) -> SVector<f64, 15> {
        let mut d = SVector::<f64, 15>::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&(y.p - x.p));
        d.fixed_rows_mut::<3>(3).copy_from(&(y.v - x.v));
        d.fixed_rows_mut::<3>(6).copy_from(&so3::log(&(x.q.inverse() * y.q)));
        d.fixed_rows_mut::<3>(9).copy_from(&(y.b_a - x.b_a));
        d.fixed_rows_mut::<3>(12).copy_from(&(y.b_g - x.b_g));
        d
    }
}

/// The discrete transition's non-trivial blocks for one interval; see the module docs.
#[derive(Debug, Clone, Copy)]
struct Transition {
    h: f64,
    /// `∂v'/∂δθ = −(h/2) R ([f̃₀]× + [E f̃₁]×)`.
    a: Matrix3<f64>,
    /// `∂v'/∂δb_a = −(h/2) R (I + E)`.
    b: Matrix3<f64>,
    /// `∂v'/∂δb_g = (h²/2) R E [f̃₁]× J_r(ω̃h)`.
    g: Matrix3<f64>,
    /// `∂θ'/∂δθ = Eᵀ`, `E = Exp(ω̃h)`.
    c: Matrix3<f64>,
    /// `∂θ'/∂δb_g = −J_r(ω̃h) h`.
    d: Matrix3<f64>,
}

impl Transition {
    /// `Φ X` for any 15-row `X`, by blocks.
    fn rows(&self, x: &Cov15) -> Cov15 {
        let mut m = *x;
        let xv = x.fixed_rows::<3>(3);
        let xt = x.fixed_rows::<3>(6);
        let xba = x.fixed_rows::<3>(9);
        let xbg = x.fixed_rows::<3>(12);
        // Row v: X_v + A X_θ + B X_ba + G X_bg; row p: X_p + h X_v + (h/2)(the same sum).
        let corr = self.a * xt + self.b * xba + self.g * xbg;
        let mv = xv + corr;
        let mp = x.fixed_rows::<3>(0) + xv * self.h + corr * (0.5 * self.h);
        let mt = self.c * xt + self.d * xbg;
        m.fixed_rows_mut::<3>(0).copy_from(&mp);
        m.fixed_rows_mut::<3>(3).copy_from(&mv);
        m.fixed_rows_mut::<3>(6).copy_from(&mt);
        m
    }
    /// The `p, v, θ` rows of `Φ x` for one 15-vector `x` (a column of `P`): the only rows `Φ`
    /// changes.
    #[inline(always)]
    fn apply(&self, x: &[f64]) -> [Vector3<f64>; 3] {
        let v3 = |i: usize| Vector3::new(x[i], x[i + 1], x[i + 2]);
        let (xp, xv, xt, xba, xbg) = (v3(0), v3(3), v3(6), v3(9), v3(12));
        let corr = self.a * xt + self.b * xba + self.g * xbg;
        [xp + xv * self.h + corr * (0.5 * self.h), xv + corr, self.c * xt + self.d * xbg]
    }

    /// `Φ P Φᵀ` for a symmetric `P`, in place. `Φ` changes only the rows (and, on the right,
    /// the columns) of `p, v, θ`: first `M`, the `p, v, θ` rows of `Φ P` (9 × 15), column by
    /// column; its bias columns are the new `(p, v, θ) × (b_a, b_g)` block; then the 9 × 9
    /// block `M Φᵀ = (Φ Mᵀ)ᵀ`, again column by column (the rows of `M`); the bias block is
    /// unchanged. 24 applications of the 3 × 3 blocks, about 1100 multiply-adds.
    fn propagate(&self, p: &mut Cov15) {
        let mut m = [[0.0; 9]; 15];
        for (j, col) in p.as_slice().chunks_exact(15).enumerate() {
            let r = self.apply(col);
            for b in 0..3 {
                m[j][3 * b..3 * b + 3].copy_from_slice(r[b].as_slice());
            }
        }
        let ps = p.as_mut_slice();
        for i in 0..9 {
            let row: [f64; 15] = std::array::from_fn(|j| m[j][i]);
            let r = self.apply(&row);
            for b in 0..3 {
                ps[15 * i + 3 * b..15 * i + 3 * b + 3].copy_from_slice(r[b].as_slice());
            }
        }
        for (j, mj) in m.iter().enumerate().skip(9) {
            ps[15 * j..15 * j + 9].copy_from_slice(mj);
            for (i, v) in mj.iter().enumerate() {
                ps[15 * i + j] = *v;
            }
        }
    }
    /// The dense matrix (tests, reports).
    fn dense(&self) -> Cov15 {
        self.rows(&Cov15::identity())
    }
}

/// What the filter has done with its measurements.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EskfCounters {
    /// IMU propagations.
    pub propagations: u64,
    /// GNSS fixes fused.
    pub gnss_fused: u64,
    /// GNSS fixes rejected by the gate.
    pub gnss_rejected: u64,
    /// Motion-capture poses fused.
    pub mocap_fused: u64,
    /// Motion-capture poses rejected by the gate.
    pub mocap_rejected: u64,
    /// Headings fused.
    pub heading_fused: u64,
    /// Headings rejected by the gate.
    pub heading_rejected: u64,
    /// Measurements older than the history (dropped).
    pub too_old: u64,
    /// Measurements fused at an earlier time and re-propagated.
    pub late_fused: u64,
}

#[derive(Debug, Clone)]
struct Snapshot {
    t: f64,
    x: Nominal,
    p: Cov15,
    /// The IMU sample at `t` (the end of the interval that led here).
    imu: ImuSample,
}

/// The error-state EKF; see the module docs.
#[derive(Debug, Clone)]
pub struct Eskf {
    params: EskfParams,
    x: Nominal,
    p: Cov15,
    q_diag: [f64; 4],
    last_imu: Option<ImuSample>,
    history: VecDeque<Snapshot>,
    counters: EskfCounters,
    last_gnss_rejected: bool,
    last_aiding_t: f64,
    gates: [f64; 7],
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

impl Eskf {
    /// A filter started at `x0` (biases zero) with the initial covariance of `params`; validated.
    pub fn new(params: EskfParams, x0: &RigidBodyState) -> Result<Self, ParamError> {
        params.validate()?;
        let mut p = Cov15::zeros();
        for (blk, s) in params.initial_std.iter().enumerate() {
            for i in 0..3 {
                p[(3 * blk + i, 3 * blk + i)] = s * s;
            }
        }
        let mut gates = [f64::INFINITY; 7];
        if let Some(pr) = params.gate_probability {
            for (k, g) in gates.iter_mut().enumerate().skip(1) {
                *g = chi2::quantile(pr, k as f64);
            }
        }
        Ok(Self {
            params,
            x: Nominal { p: x0.p_w, v: x0.v_w, q: x0.q_wb, b_a: Vector3::zeros(), b_g: Vector3::zeros() },
            p,
            q_diag: [
                params.accel_noise_density.powi(2),
                params.gyro_noise_density.powi(2),
                params.accel_bias_random_walk.powi(2),
                params.gyro_bias_random_walk.powi(2),
            ],
            last_imu: None,
            history: VecDeque::new(),
            counters: EskfCounters::default(),
            last_gnss_rejected: false,
            last_aiding_t: f64::NEG_INFINITY,
            gates,
        })
    }

    /// The tuning.
    pub fn params(&self) -> &EskfParams {
        &self.params
    }
    /// The nominal state.
    pub fn nominal(&self) -> &Nominal {
        &self.x
    }
    /// The full 15 × 15 error covariance.
    pub fn covariance15(&self) -> &Cov15 {
        &self.p
    }
    /// The counters.
    pub fn counters(&self) -> &EskfCounters {
        &self.counters
    }
    /// The filter's time (the last IMU sample's), if it has one.
    pub fn time(&self) -> Option<f64> {
        self.last_imu.map(|s| s.t)
    }

    /// The transition from IMU sample `s0` to `s1` at nominal state `x` (see the module docs).
    fn transition(x: &Nominal, s0: &ImuSample, s1: &ImuSample) -> Transition {
        let h = s1.t - s0.t;
        let r = x.q.to_rotation_matrix().into_inner();
        let w = (s0.gyro_b + s1.gyro_b) * 0.5 - x.b_g;
        let wh = w * h;
        let e = so3::exp_matrix(&wh);
        let jr = so3::right_jacobian(&wh);
        let f0 = s0.accel_b - x.b_a;
        let f1 = s1.accel_b - x.b_a;
        let re = r * e;
        Transition {
            h,
            a: -(r * (hat(&f0) + hat(&(e * f1)))) * (0.5 * h),
            b: -(r + re) * (0.5 * h),
            g: re * hat(&f1) * jr * (0.5 * h * h),
            c: e.transpose(),
            d: -jr * h,
        }
    }

    /// The nominal map from IMU sample `s0` to `s1` (raw samples; the biases of `x` are
    /// removed here): `R' = R Exp(ω̃h)` with the mean rate, the world-frame acceleration
    /// averaged over the interval's ends `ā = ½(R f̃₀ + R' f̃₁) − g e₃`, `v' = v + ā h`,
    /// `p' = p + v h + ā h²/2`.
    pub fn propagate_nominal(x: &Nominal, s0: &ImuSample, s1: &ImuSample, g: f64) -> Nominal {
        let h = s1.t - s0.t;
        let w = (s0.gyro_b + s1.gyro_b) * 0.5 - x.b_g;
        let q1 = so3::compose(&x.q, &(w * h));
        let a = (x.q * (s0.accel_b - x.b_a) + q1 * (s1.accel_b - x.b_a)) * 0.5 - Vector3::new(0.0, 0.0, g);
        Nominal { p: x.p + x.v * h + a * (0.5 * h * h), v: x.v + a * h, q: q1, b_a: x.b_a, b_g: x.b_g }
    }

    /// The dense transition `Φ` from IMU sample `s0` to `s1` (for tests and reports).
    pub fn transition_matrix(x: &Nominal, s0: &ImuSample, s1: &ImuSample) -> Cov15 {
        Self::transition(x, s0, s1).dense()
    }

    /// One propagation of state and covariance from `a` to `b` (IMU samples), `b.t > a.t`.
    fn step(&mut self, a: &ImuSample, b: &ImuSample) {
        let h = b.t - a.t;
        let tr = Self::transition(&self.x, a, b);
        self.x = Self::propagate_nominal(&self.x, a, b, self.params.gravity);
        tr.propagate(&mut self.p);
        for (blk, q) in [(1, self.q_diag[0]), (2, self.q_diag[1]), (3, self.q_diag[2]), (4, self.q_diag[3])] {
            for i in 0..3 {
                self.p[(3 * blk + i, 3 * blk + i)] += q * h;
            }
        }
        self.counters.propagations += 1;
    }

    fn push_history(&mut self, imu: ImuSample) {
        if self.params.history <= 0.0 {
            return;
        }
        self.history.push_back(Snapshot { t: imu.t, x: self.x, p: self.p, imu });
        while let Some(f) = self.history.front() {
            if f.t < imu.t - self.params.history - 1e-12 {
                self.history.pop_front();
            } else {
                break;
            }
        }
    }

    /// The body rate the gyro reads now, bias removed.
    fn rate(&self) -> Vector3<f64> {
        self.last_imu.map_or(Vector3::zeros(), |s| s.gyro_b - self.x.b_g)
    }
}

impl Estimator for Eskf {
    fn predict(&mut self, imu: &ImuSample) {
        match self.last_imu {
            Some(a) if imu.t > a.t => {
                self.step(&a, imu);
                self.last_imu = Some(*imu);
                self.push_history(*imu);
            }
            Some(_) => {}
            None => {
                self.last_imu = Some(*imu);
                self.push_history(*imu);
            }
        }
    }

    fn correct(&mut self, y: &Measurement) {
        let t_m = y.t();
        match self.time() {
            Some(t) if t_m < t - 1e-9 => {
                self.fuse_late(y, t_m);
            }
            _ => {
                self.fuse(y);
                if let Some(b) = self.history.back_mut() {
                    b.x = self.x;
                    b.p = self.p;
                }
            }
        }
    }

    fn estimate(&self) -> RigidBodyState {
        RigidBodyState { p_w: self.x.p, v_w: self.x.v, q_wb: self.x.q, w_b: self.rate() }
    }

    fn covariance(&self) -> Option<ErrorCovariance> {
        Some(self.p.fixed_view::<9, 9>(0, 0).into_owned())
    }

    fn health(&self) -> Health {
        let finite = self.x.p.iter().chain(self.x.v.iter()).all(|v| v.is_finite())
            && self.p.iter().all(|v| v.is_finite());
        if !finite || (0..15).any(|i| self.p[(i, i)] <= 0.0) {
            return Health::Failed("state or covariance not finite, or a variance not positive".into());
        }
        if self.last_gnss_rejected {
            return Health::Degraded("last GNSS fix rejected by the innovation gate".into());
        }
        if let Some(t) = self.time()
            && t - self.last_aiding_t > self.params.aiding_timeout
        {
            return Health::Degraded(format!(
                "no aiding measurement fused for {:.2} s",
                t - self.last_aiding_t
            ));
        }
        Health::Ok
    }

    /// The counters ([`EskfCounters`]) and the bias estimates, named `eskf_*`.
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        let c = &self.counters;
        out.extend([
            ("eskf_gnss_fused", c.gnss_fused as f64),
            ("eskf_gnss_rejected", c.gnss_rejected as f64),
            ("eskf_mocap_fused", c.mocap_fused as f64),
            ("eskf_mocap_rejected", c.mocap_rejected as f64),
            ("eskf_heading_fused", c.heading_fused as f64),
            ("eskf_heading_rejected", c.heading_rejected as f64),
            ("eskf_too_old", c.too_old as f64),
            ("eskf_late_fused", c.late_fused as f64),
            ("eskf_accel_bias_x_mps2", self.x.b_a.x),
            ("eskf_accel_bias_y_mps2", self.x.b_a.y),
            ("eskf_accel_bias_z_mps2", self.x.b_a.z),
            ("eskf_gyro_bias_x_radps", self.x.b_g.x),
            ("eskf_gyro_bias_y_radps", self.x.b_g.y),
            ("eskf_gyro_bias_z_radps", self.x.b_g.z),
        ]);
    }
}

#[cfg(test)]
mod tests;
