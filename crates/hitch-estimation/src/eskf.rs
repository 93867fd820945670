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

use crate::chi2;
use hitch_core::so3::{self, hat};
use hitch_core::{
    ErrorCovariance, Estimator, GRAVITY, GnssSample, Health, ImuSample, Measurement, ParamError,
    RigidBodyState,
};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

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

/// Inverse of a symmetric positive-definite `M × M` matrix through its Cholesky factor
/// `S = L Lᵀ`: `S⁻¹ = L⁻ᵀ L⁻¹`, with `M` square roots and `M` divisions; `None` when `S` is not
/// positive definite (or not finite). For the small innovation covariances of the updates, a
/// third of the time of the general factorisation and solve.
// Triangular index arithmetic (rows i, columns j, inner k) reads as the textbook recurrences.
#[allow(clippy::needless_range_loop)]
fn spd_inverse<const M: usize>(s: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    let mut l = [[0.0; M]; M];
    let mut inv_diag = [0.0; M];
    for j in 0..M {
        let mut d = s[(j, j)];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        l[j][j] = d.sqrt();
        inv_diag[j] = 1.0 / l[j][j];
        for i in j + 1..M {
            let mut v = s[(i, j)];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v * inv_diag[j];
        }
    }
    // L⁻¹, lower triangular.
    let mut li = [[0.0; M]; M];
    for j in 0..M {
        li[j][j] = inv_diag[j];
        for i in j + 1..M {
            let mut v = 0.0;
            for k in j..i {
                v -= l[i][k] * li[k][j];
            }
            li[i][j] = v * inv_diag[i];
        }
    }
    Some(SMatrix::from_fn(|a, b| (a.max(b)..M).map(|k| li[k][a] * li[k][b]).sum()))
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

    /// A gated Joseph-form update with residual `r`, Jacobian `h`, noise variances `rdiag`.
    /// Returns false when gated out.
    ///
    /// `H` is used by its non-zero 3-column blocks only (a GNSS fix without lever arm touches
    /// `p` and `v`, a heading `θ`). The covariance is Joseph's `(I − KH) P (I − KH)ᵀ + K R Kᵀ`
    /// for the gain actually used, `K = U G` (`U = PHᵀ`, `G` the computed `S⁻¹`), which is
    /// `P − U C Uᵀ` with `C = G + Gᵀ − G S Gᵀ` formed in the measurement space; evaluated on
    /// the upper triangle and mirrored, so the result is symmetric by construction.
    fn update<const M: usize>(
        &mut self,
        r: &SVector<f64, M>,
        h: &SMatrix<f64, M, 15>,
        rdiag: &SVector<f64, M>,
    ) -> bool {
        // Plain column arrays (`x[c][i]`: row i of column c) for the 15 × M products; P is
        // column-major, so its column j is `p[15 j .. 15 j + 15]`.
        let p: &[f64] = self.p.as_slice();
        let col = |j: usize| -> &[f64] { &p[15 * j..15 * j + 15] };
        // P Hᵀ and H P Hᵀ, by the 3-column blocks of H: zero (skipped), three rows of the
        // identity with the other rows zero (copies), or general.
        let mut ph = [[0.0; 15]; M];
        let mut s = SMatrix::<f64, M, M>::from_diagonal(rdiag);
        let mut kinds = [None; 5];
        for (b, kind) in kinds.iter_mut().enumerate() {
            let hb = h.fixed_columns::<3>(3 * b);
            if hb.iter().all(|v| *v == 0.0) {
                continue;
            }
            let unit = (0..M.saturating_sub(2)).find(|&r0| {
                (0..M).all(|row| {
                    (0..3).all(|t| hb[(row, t)] == if row >= r0 && row - r0 == t { 1.0 } else { 0.0 })
                })
            });
            *kind = Some(unit);
            match unit {
                Some(r0) => {
                    for t in 0..3 {
                        ph[r0 + t].copy_from_slice(col(3 * b + t));
                    }
                }
                None => {
                    for (c, phc) in ph.iter_mut().enumerate() {
                        for t in 0..3 {
                            let w = hb[(c, t)];
                            if w != 0.0 {
                                for (o, x) in phc.iter_mut().zip(col(3 * b + t)) {
                                    *o += w * x;
                                }
                            }
                        }
                    }
                }
            }
        }
        for (b, kind) in kinds.iter().enumerate() {
            for c in 0..M {
                match kind {
                    None => {}
                    Some(Some(r0)) => {
                        for t in 0..3 {
                            s[(r0 + t, c)] += ph[c][3 * b + t];
                        }
                    }
                    Some(None) => {
                        for a in 0..M {
                            s[(a, c)] += (0..3).map(|t| h[(a, 3 * b + t)] * ph[c][3 * b + t]).sum::<f64>();
                        }
                    }
                }
            }
        }
        // S⁻¹ once (M × M, through its Cholesky factor): the gain is then products.
        let Some(s_inv) = spd_inverse(&s) else { return false };
        let d2 = r.dot(&(s_inv * r));
        if d2.is_nan() || d2 > self.gates[M.min(6)] {
            return false;
        }
        // The gain is K = U G with U = P Hᵀ, G = S⁻¹ as computed. Joseph's covariance for that
        // gain, (I − KH) P (I − KH)ᵀ + K R Kᵀ = P − U C Uᵀ with C = G + Gᵀ − G S Gᵀ, formed in
        // the measurement space (M × M); an error E in G leaves C = S⁻¹ − E S Eᵀ: second order.
        let c = s_inv + s_inv.transpose() - s_inv * s * s_inv.transpose();
        let c = (c + c.transpose()) * 0.5;
        // V = U C, then P − V Uᵀ on the upper triangle, column by column (contiguous axpys,
        // which vectorise), mirrored.
        let mut v = [[0.0; 15]; M];
        for (col, vc) in v.iter_mut().enumerate() {
            for (m, um) in ph.iter().enumerate() {
                let a = c[(m, col)];
                for (o, x) in vc.iter_mut().zip(um) {
                    *o += a * x;
                }
            }
        }
        for (j, pc) in self.p.as_mut_slice().chunks_exact_mut(15).enumerate() {
            for m in 0..M {
                let a = ph[m][j];
                for (o, vm) in pc[..=j].iter_mut().zip(&v[m]) {
                    *o -= vm * a;
                }
            }
        }
        let pa: &mut [f64; 225] = self.p.as_mut_slice().try_into().expect("15 x 15");
        for j in 0..15 {
            for i in 0..j {
                pa[15 * i + j] = pa[15 * j + i];
            }
        }
        // δx = K r = U (G r).
        let gr = s_inv * r;
        let dx = SVector::<f64, 15>::from_fn(|i, _| (0..M).map(|m| ph[m][i] * gr[m]).sum());
        self.x = self.x.plus(&dx);
        true
    }

    /// The GNSS measurement model at the current state: the predicted antenna position and
    /// velocity `[p + R l, v + R (ω̃ × l)]` and their Jacobian `H` (6 × 15; the first three rows
    /// are the position's); see the module docs.
    pub fn gnss_model(&self) -> (SVector<f64, 6>, SMatrix<f64, 6, 15>) {
        let r_wb = self.x.q.to_rotation_matrix().into_inner();
        let l = self.params.gnss_lever_arm_b;
        let wl = self.rate().cross(&l);
        let mut h = SMatrix::<f64, 6, 15>::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
        h.fixed_view_mut::<3, 3>(0, 6).copy_from(&(-(r_wb * hat(&l))));
        h.fixed_view_mut::<3, 3>(3, 3).copy_from(&Matrix3::identity());
        h.fixed_view_mut::<3, 3>(3, 6).copy_from(&(-(r_wb * hat(&wl))));
        h.fixed_view_mut::<3, 3>(3, 12).copy_from(&(r_wb * hat(&l)));
        let (p, v) = (self.x.p + r_wb * l, self.x.v + r_wb * wl);
        (SVector::<f64, 6>::from_iterator(p.iter().chain(v.iter()).copied()), h)
    }

    /// Gated update with a GNSS fix: position (3) and, when present, velocity (3).
    fn gnss_update(&mut self, g: &GnssSample) -> bool {
        let pr = &self.params;
        let sp = g.std_p_w.unwrap_or(Vector3::new(
            pr.gnss_horizontal_std,
            pr.gnss_horizontal_std,
            pr.gnss_vertical_std,
        ));
        let s2 = sp.map(|s| s * s);
        let (z_hat, h) = self.gnss_model();
        let rp: Vector3<f64> = g.p_w - z_hat.fixed_rows::<3>(0);
        match g.v_w {
            None => self.update(&rp, &h.fixed_rows::<3>(0).into_owned(), &s2),
            Some(v) => {
                let sv = g.std_v.unwrap_or(pr.gnss_velocity_std);
                let rv: Vector3<f64> = v - z_hat.fixed_rows::<3>(3);
                let r = SVector::<f64, 6>::from_iterator(rp.iter().chain(rv.iter()).copied());
                let rd = SVector::<f64, 6>::from_iterator(s2.iter().copied().chain([sv * sv; 3]));
                self.update(&r, &h, &rd)
            }
        }
    }

    /// The heading Jacobian row `∂ψ/∂δθ` at attitude `q`.
    pub fn heading_jacobian(q: &UnitQuaternion<f64>) -> Vector3<f64> {
        let r = q.to_rotation_matrix().into_inner();
        let n = r[(0, 0)].powi(2) + r[(1, 0)].powi(2);
        Vector3::new(
            0.0,
            (r[(1, 0)] * r[(0, 2)] - r[(0, 0)] * r[(1, 2)]) / n,
            (r[(0, 0)] * r[(1, 1)] - r[(1, 0)] * r[(0, 1)]) / n,
        )
    }

    /// Fuse `y` at the current state; returns whether it was accepted.
    fn fuse(&mut self, y: &Measurement) -> bool {
        let ok = match y {
            Measurement::Gnss(g) => {
                let ok = self.gnss_update(g);
                self.last_gnss_rejected = !ok;
                if ok {
                    self.counters.gnss_fused += 1
                } else {
                    self.counters.gnss_rejected += 1
                }
                ok
            }
            Measurement::Mocap(m) => {
                let mut h = SMatrix::<f64, 6, 15>::zeros();
                h.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
                h.fixed_view_mut::<3, 3>(3, 6).copy_from(&Matrix3::identity());
                let rp = m.p_w - self.x.p;
                let rt = so3::log(&(self.x.q.inverse() * m.q_wb));
                let r = SVector::<f64, 6>::from_iterator(rp.iter().chain(rt.iter()).copied());
                let (sp, sa) =
                    (self.params.mocap_position_std.powi(2), self.params.mocap_attitude_std.powi(2));
                let rd = SVector::<f64, 6>::from_column_slice(&[sp, sp, sp, sa, sa, sa]);
                let ok = self.update(&r, &h, &rd);
                if ok {
                    self.counters.mocap_fused += 1
                } else {
                    self.counters.mocap_rejected += 1
                }
                ok
            }
            Measurement::Heading(hd) => {
                let r_wb = self.x.q.to_rotation_matrix().into_inner();
                let psi = r_wb[(1, 0)].atan2(r_wb[(0, 0)]);
                let mut h = SMatrix::<f64, 1, 15>::zeros();
                h.fixed_view_mut::<1, 3>(0, 6).copy_from(&Self::heading_jacobian(&self.x.q).transpose());
                let r = SVector::<f64, 1>::new(wrap(hd.yaw - psi));
                let ok = self.update(&r, &h, &SVector::<f64, 1>::new(self.params.heading_std.powi(2)));
                if ok {
                    self.counters.heading_fused += 1
                } else {
                    self.counters.heading_rejected += 1
                }
                ok
            }
            _ => false,
        };
        if ok {
            self.last_aiding_t = self.last_aiding_t.max(y.t());
        }
        ok
    }

    /// Go back to `t_m`, fuse `y` there and re-propagate to the present with the stored IMU
    /// samples. False when `t_m` is older than the history.
    fn fuse_late(&mut self, y: &Measurement, t_m: f64) -> bool {
        let Some(i) = self.history.iter().rposition(|s| s.t <= t_m + 1e-12) else {
            self.counters.too_old += 1;
            return false;
        };
        let s = self.history[i].clone();
        let later: Vec<ImuSample> = self.history.iter().skip(i + 1).map(|s| s.imu).collect();
        self.history.truncate(i + 1);
        self.x = s.x;
        self.p = s.p;
        let mut prev = s.imu;
        // The part of the next interval up to t_m, with the sample interpolated linearly; the
        // fused state at t_m becomes a snapshot of its own, so a later measurement in the same
        // interval keeps this one's correction.
        let mut partial = false;
        if let Some(next) = later.first()
            && t_m > s.t + 1e-12
        {
            let f = (t_m - s.t) / (next.t - s.t);
            let mid = ImuSample {
                t: t_m,
                gyro_b: prev.gyro_b + (next.gyro_b - prev.gyro_b) * f,
                accel_b: prev.accel_b + (next.accel_b - prev.accel_b) * f,
            };
            self.step(&prev, &mid);
            prev = mid;
            partial = true;
        }
        let ok = self.fuse(y);
        if partial {
            self.history.push_back(Snapshot { t: prev.t, x: self.x, p: self.p, imu: prev });
        } else if let Some(b) = self.history.back_mut() {
            b.x = self.x;
            b.p = self.p;
        }
        for imu in later {
            self.step(&prev, &imu);
            self.push_history(imu);
            prev = imu;
        }
        self.last_imu = Some(prev);
        self.counters.late_fused += 1;
        ok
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
mod tests {
    use super::*;
    use hitch_core::{HeadingSample, MocapSample};

    fn moving_state() -> Nominal {
        Nominal {
            p: Vector3::new(1.0, -2.0, 3.0),
            v: Vector3::new(0.5, 0.2, -0.1),
            q: UnitQuaternion::from_euler_angles(0.2, -0.3, 1.1),
            b_a: Vector3::new(0.02, -0.01, 0.03),
            b_g: Vector3::new(0.001, 0.002, -0.003),
        }
    }

    /// Two IMU samples 10 ms apart of a vehicle turning and accelerating (the samples differ,
    /// so every term of the interval's average is exercised).
    fn two_samples() -> (ImuSample, ImuSample) {
        let s0 =
            ImuSample { t: 1.0, gyro_b: Vector3::new(0.4, -0.7, 1.2), accel_b: Vector3::new(0.3, -0.2, 9.9) };
        let s1 = ImuSample {
            t: 1.01,
            gyro_b: Vector3::new(0.5, -0.6, 1.3),
            accel_b: Vector3::new(0.8, 0.1, 10.4),
        };
        (s0, s1)
    }

    #[test]
    fn transition_matches_finite_differences_of_the_nominal_map() {
        let x = moving_state();
        let (s0, s1) = two_samples();
        let g = GRAVITY;
        let phi = Eskf::transition_matrix(&x, &s0, &s1);
        let y0 = Eskf::propagate_nominal(&x, &s0, &s1, g);
        let eps = 1e-6;
        for j in 0..15 {
            let mut d = SVector::<f64, 15>::zeros();
            d[j] = eps;
            let yp = Eskf::propagate_nominal(&x.plus(&d), &s0, &s1, g);
            d[j] = -eps;
            let ym = Eskf::propagate_nominal(&x.plus(&d), &s0, &s1, g);
            let col = (Nominal::minus(&yp, &y0) - Nominal::minus(&ym, &y0)) / (2.0 * eps);
            for i in 0..15 {
                assert!((col[i] - phi[(i, j)]).abs() < 1e-8, "Φ[{i},{j}] {} vs fd {}", phi[(i, j)], col[i]);
            }
        }
    }

    #[test]
    fn blockwise_propagation_equals_the_dense_product() {
        let x = moving_state();
        let (s0, s1) = two_samples();
        let tr = Eskf::transition(&x, &s0, &s1);
        let a = Cov15::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01 + if i == j { 1.0 } else { 0.0 });
        let p = a * a.transpose();
        let phi = tr.dense();
        let dense = phi * p * phi.transpose();
        let mut q = p;
        tr.propagate(&mut q);
        assert!((q - dense).norm() < 1e-12 * dense.norm());
    }

    #[test]
    fn measurement_jacobians_match_finite_differences() {
        let x = moving_state();
        let eps = 1e-6;
        // Heading.
        let hj = Eskf::heading_jacobian(&x.q);
        let yaw = |q: &UnitQuaternion<f64>| {
            let r = q.to_rotation_matrix().into_inner();
            r[(1, 0)].atan2(r[(0, 0)])
        };
        for k in 0..3 {
            let mut d = Vector3::zeros();
            d[k] = eps;
            let fd = (yaw(&so3::compose(&x.q, &d)) - yaw(&so3::compose(&x.q, &-d))) / (2.0 * eps);
            assert!((fd - hj[k]).abs() < 1e-8, "heading {k}: {fd} vs {}", hj[k]);
        }
        // GNSS with a lever arm: h(x) = [p + R l, v + R (ω̃ × l)], ω̃ = ω_m − b_g.
        let prm = EskfParams { gnss_lever_arm_b: Vector3::new(0.1, -0.05, 0.2), ..Default::default() };
        let w_m = Vector3::new(0.3, -0.4, 0.8);
        let h_of = |x: &Nominal| {
            let l = prm.gnss_lever_arm_b;
            let p = x.p + x.q * l;
            let v = x.v + x.q * (w_m - x.b_g).cross(&l);
            SVector::<f64, 6>::from_iterator(p.iter().chain(v.iter()).copied())
        };
        let mut f =
            Eskf::new(prm, &RigidBodyState { p_w: x.p, v_w: x.v, q_wb: x.q, w_b: Vector3::zeros() }).unwrap();
        f.x = x;
        f.last_imu = Some(ImuSample { t: 0.0, gyro_b: w_m, accel_b: Vector3::zeros() });
        // The filter's own model and Jacobian (what its update uses), against h and its
        // central differences.
        let (z_hat, h) = f.gnss_model();
        assert!((z_hat - h_of(&x)).norm() < 1e-14);
        for j in 0..15 {
            let mut d = SVector::<f64, 15>::zeros();
            d[j] = eps;
            let col = (h_of(&x.plus(&d)) - h_of(&x.plus(&-d))) / (2.0 * eps);
            for i in 0..6 {
                assert!((col[i] - h[(i, j)]).abs() < 1e-8, "H[{i},{j}] {} vs fd {}", h[(i, j)], col[i]);
            }
        }
    }

    /// A static vehicle: IMU reads gravity (with the given biases), GNSS at 5 Hz.
    fn static_run(f: &mut Eskf, seconds: f64, gnss: impl Fn(f64) -> Option<Vector3<f64>>) {
        let n = (seconds / 0.005).round() as usize;
        let t0 = f.time().unwrap_or(0.0);
        for k in 0..=n {
            let t = t0 + k as f64 * 0.005;
            f.predict(&ImuSample { t, gyro_b: Vector3::zeros(), accel_b: Vector3::new(0.0, 0.0, GRAVITY) });
            if k % 40 == 0
                && let Some(p) = gnss(t)
            {
                f.correct(&Measurement::Gnss(GnssSample {
                    t,
                    p_w: p,
                    v_w: Some(Vector3::zeros()),
                    std_p_w: None,
                    std_v: None,
                }));
            }
        }
    }

    #[test]
    fn gate_rejects_a_planted_outlier_and_counts_it() {
        let x0 = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0));
        let mut f = Eskf::new(EskfParams::default(), &x0).unwrap();
        static_run(&mut f, 5.0, |_| Some(x0.p_w));
        let before = f.nominal().p;
        f.correct(&Measurement::Gnss(GnssSample {
            t: f.time().unwrap(),
            p_w: x0.p_w + Vector3::new(10.0, 0.0, 0.0),
            v_w: Some(Vector3::zeros()),
            std_p_w: None,
            std_v: None,
        }));
        assert_eq!(f.counters().gnss_rejected, 1);
        assert_eq!(f.nominal().p, before);
        assert!(matches!(f.health(), Health::Degraded(_)));
        static_run(&mut f, 0.5, |_| Some(x0.p_w));
        assert_eq!(f.health(), Health::Ok);
        assert_eq!(f.counters().gnss_rejected, 1);
    }

    #[test]
    fn spd_inverse_matches_the_general_inverse_and_rejects_indefinite() {
        let a = SMatrix::<f64, 6, 6>::from_fn(|i, j| {
            ((i * 5 + j * 2) % 7) as f64 * 0.1 + if i == j { 0.5 } else { 0.0 }
        });
        let s = a * a.transpose();
        let inv = spd_inverse(&s).unwrap();
        assert!((inv - s.try_inverse().unwrap()).norm() < 1e-10 * inv.norm());
        assert!((inv * s - SMatrix::<f64, 6, 6>::identity()).norm() < 1e-10);
        let mut bad = s;
        bad[(3, 3)] = -1.0;
        assert!(spd_inverse(&bad).is_none());
        assert!(spd_inverse(&SMatrix::<f64, 1, 1>::new(f64::NAN)).is_none());
    }

    #[test]
    fn the_update_equals_the_factored_joseph_form() {
        // A dense SPD covariance and a GNSS model with a lever arm (H has p, v, θ and b_g blocks).
        let prm = EskfParams {
            gnss_lever_arm_b: Vector3::new(0.1, -0.05, 0.2),
            gate_probability: None,
            ..Default::default()
        };
        let mut f = Eskf::new(prm, &RigidBodyState::at_rest(Vector3::zeros())).unwrap();
        f.x = moving_state();
        f.last_imu =
            Some(ImuSample { t: 0.0, gyro_b: Vector3::new(0.3, -0.4, 0.8), accel_b: Vector3::zeros() });
        let a = Cov15::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01 + if i == j { 0.2 } else { 0.0 });
        f.p = a * a.transpose();
        let (_, h) = f.gnss_model();
        let rdiag = SVector::<f64, 6>::from_column_slice(&[4e-4, 4e-4, 9e-4, 2.5e-3, 2.5e-3, 2.5e-3]);
        let r = SVector::<f64, 6>::from_column_slice(&[0.01, -0.02, 0.03, 0.01, 0.0, -0.01]);
        let p0 = f.p;
        let rm = SMatrix::<f64, 6, 6>::from_diagonal(&rdiag);
        let s = h * p0 * h.transpose() + rm;
        let k = p0 * h.transpose() * s.try_inverse().unwrap();
        let l = Cov15::identity() - k * h;
        let joseph = l * p0 * l.transpose() + k * rm * k.transpose();
        assert!(f.update(&r, &h, &rdiag));
        assert!((f.p - joseph).norm() < 1e-12 * joseph.norm(), "{:e}", (f.p - joseph).norm());
        assert_eq!(f.p, f.p.transpose());
    }

    #[test]
    fn dead_reckoning_of_a_turning_vehicle_matches_the_closed_form() {
        // Yawing at ω with a constant body-frame specific force (a, 0, g): the world-frame
        // acceleration a·(cos ωt, sin ωt, 0) integrates to v = (a/ω)(sin ωt, 1 − cos ωt, 0),
        // p = (a/ω²)(1 − cos ωt, ωt − sin ωt, 0). Noise-free samples at 200 Hz for 2 s.
        let (w, a, h) = (1.5, 2.0, 0.005);
        let params = EskfParams { gate_probability: None, ..EskfParams::default() };
        let mut f = Eskf::new(params, &RigidBodyState::at_rest(Vector3::zeros())).unwrap();
        let sample = |k: u32| ImuSample {
            t: k as f64 * h,
            gyro_b: Vector3::new(0.0, 0.0, w),
            accel_b: Vector3::new(a, 0.0, params.gravity),
        };
        for k in 0..=400 {
            f.predict(&sample(k));
        }
        let t = 2.0;
        let v = Vector3::new((w * t).sin(), 1.0 - (w * t).cos(), 0.0) * (a / w);
        let p = Vector3::new(1.0 - (w * t).cos(), w * t - (w * t).sin(), 0.0) * (a / (w * w));
        let x = f.nominal();
        // Second order in h: the errors are O(h²) (1.2e-5 m/s and 2.0e-5 m here); holding the
        // start-of-interval attitude would leave ½ ω h a t ≈ 1.5e-2 m/s in velocity.
        assert!((x.v - v).norm() < 3e-5, "velocity error {:e}", (x.v - v).norm());
        assert!((x.p - p).norm() < 4e-5, "position error {:e}", (x.p - p).norm());
        assert!((x.q.angle() - w * t).abs() < 1e-12);
    }

    #[test]
    fn a_late_fix_is_fused_at_its_capture_time() {
        // Two filters see the same IMU data and the same fixes (5 Hz); one fuses each fix when
        // it is taken, the other receives it 100 ms later. Fusing at the capture time and
        // re-propagating with the stored IMU samples gives the same state and covariance.
        let truth_p = |t: f64| Vector3::new(0.3 * t * t, -0.1 * t, 2.0);
        let acc = Vector3::new(0.6, 0.0, GRAVITY);
        let x0 = RigidBodyState::at_rest(truth_p(0.0));
        let mut on_time = Eskf::new(EskfParams::default(), &x0).unwrap();
        let mut late = on_time.clone();
        let mut queue: VecDeque<(f64, Measurement)> = VecDeque::new();
        let t_end = 3.0;
        for k in 0..=600 {
            let t = k as f64 * 0.005;
            let imu = ImuSample { t, gyro_b: Vector3::new(0.0, 0.0, 0.02), accel_b: acc };
            on_time.predict(&imu);
            late.predict(&imu);
            if k % 40 == 0 {
                let m = Measurement::Gnss(GnssSample {
                    t,
                    p_w: truth_p(t) + Vector3::new(0.01, -0.02, 0.005) * (k as f64).sin(),
                    v_w: Some(Vector3::new(0.6 * t, -0.1, 0.0)),
                    std_p_w: None,
                    std_v: None,
                });
                // Only the fixes the late filter will have received by the end.
                if t + 0.1 <= t_end + 1e-12 {
                    on_time.correct(&m);
                }
                queue.push_back((t + 0.1, m));
            }
            while queue.front().is_some_and(|(a, _)| *a <= t + 1e-12) {
                let (_, m) = queue.pop_front().unwrap();
                late.correct(&m);
            }
        }
        assert_eq!(late.counters().late_fused, 15, "{:?}", late.counters());
        assert_eq!(late.counters().gnss_fused, on_time.counters().gnss_fused);
        let d = Nominal::minus(late.nominal(), on_time.nominal()).norm();
        let dp = (late.covariance15() - on_time.covariance15()).norm() / on_time.covariance15().norm();
        assert!(d < 1e-12 && dp < 1e-12, "state {d}, covariance {dp}");
    }

    #[test]
    fn mocap_and_heading_updates_correct_attitude_and_biases() {
        // Gyro bias 0.01 rad/s on z, accel bias 0.05 on x: mocap at 50 Hz estimates both.
        let x0 = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
        let mut f = Eskf::new(EskfParams::default(), &x0).unwrap();
        let bg = Vector3::new(0.0, 0.0, 0.01);
        let ba = Vector3::new(0.05, 0.0, 0.0);
        for k in 0..=6000 {
            let t = k as f64 * 0.005;
            f.predict(&ImuSample { t, gyro_b: bg, accel_b: Vector3::new(0.0, 0.0, GRAVITY) + ba });
            if k % 4 == 0 {
                f.correct(&Measurement::Mocap(MocapSample { t, p_w: x0.p_w, q_wb: x0.q_wb }));
            }
            if k % 20 == 0 {
                f.correct(&Measurement::Heading(HeadingSample { t, yaw: 0.0 }));
            }
        }
        let n = f.nominal();
        assert!((n.b_g - bg).norm() < 1e-3, "b_g {:?}", n.b_g);
        assert!((n.b_a - ba).norm() < 5e-3, "b_a {:?}", n.b_a);
        assert!(f.counters().heading_fused > 0 && f.counters().mocap_rejected == 0);
        // Covariance symmetric and positive definite.
        let p = f.covariance15();
        assert!((p - p.transpose()).norm() == 0.0 && p.cholesky().is_some());
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let p = EskfParams { accel_noise_density: -1.0, ..Default::default() };
        let e = Eskf::new(p, &RigidBodyState::default()).unwrap_err().to_string();
        assert!(e.contains("accel_noise_density") && e.contains("-1"), "{e}");
        let p = EskfParams { gate_probability: Some(1.5), ..Default::default() };
        assert!(
            Eskf::new(p, &RigidBodyState::default()).unwrap_err().to_string().contains("gate_probability")
        );
    }
}
