//! Analytic reference primitives: hover, smoothed step, circle with smooth ramp-in, figure-eight.
//!
//! Every primitive gives position to snap and yaw to its second derivative in closed form.
//! Curves parametrised by a phase `θ(t)` (circle, figure-eight) are differentiated with Faà di
//! Bruno's formula, so a phase that ramps its rate smoothly from rest keeps all derivatives exact.

use hitch_core::error::{check_finite, check_non_negative, check_positive, check_vec3};
use hitch_core::{FlatReference, ParamError, Trajectory};
use nalgebra::Vector3;

/// The 9th-degree smoothstep `σ(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹` on `[0, 1]` and its
/// first five derivatives in `τ` (`σ(0) = 0`, `σ(1) = 1`, derivatives 1–4 zero at both ends).
/// Clamped outside `[0, 1]`.
pub fn smoothstep9(tau: f64) -> [f64; 6] {
    if tau <= 0.0 {
        return [0.0; 6];
    }
    if tau >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    }
    // Coefficients of τ^k, k = 0..9.
    const C: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
    poly_derivs(&C, tau)
}

/// Integral of [`smoothstep9`] from 0 to `τ` (for `τ ≤ 1`), used to ramp a phase rate.
fn smoothstep9_integral(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    let c = [126.0 / 6.0, -420.0 / 7.0, 540.0 / 8.0, -315.0 / 9.0, 70.0 / 10.0];
    let mut acc = 0.0;
    for (k, ck) in c.iter().enumerate() {
        acc += ck * t.powi(6 + k as i32);
    }
    acc + (tau - 1.0).max(0.0)
}

/// Value and first five derivatives of a polynomial with coefficients `c[k]` of `x^k`.
fn poly_derivs<const N: usize>(c: &[f64; N], x: f64) -> [f64; 6] {
    let mut out = [0.0; 6];
    for (d, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for k in (d..N).rev() {
            let mut fall = 1.0;
            for m in 0..d {
                fall *= (k - m) as f64;
            }
            acc = acc * x + c[k] * fall;
        }
        // Horner from the top: Σ_{k ≥ d} c_k k!/(k−d)! x^(k−d).
        *o = acc;
    }
    out
}

/// Hold a point with a fixed heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hover {
    /// Position (m).
    pub p: Vector3<f64>,
    /// Heading (rad).
    pub yaw: f64,
}

impl Trajectory for Hover {
    type Output = FlatReference;
    fn eval(&self, _t: f64) -> FlatReference {
        FlatReference::hover(self.p, self.yaw)
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
    fn same_as(&self, other: &Self) -> bool {
        self == other
    }
}

/// A step from `from` to `to` starting at `t0`, smoothed over `duration` by [`smoothstep9`]
/// (rest to rest, zero velocity to snap at both ends). Yaw likewise from `yaw_from` to `yaw_to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothStep {
    /// Start position (m).
    pub from: Vector3<f64>,
    /// End position (m).
    pub to: Vector3<f64>,
    /// Start heading (rad).
    pub yaw_from: f64,
    /// End heading (rad).
    pub yaw_to: f64,
    /// Time the step starts (s).
    pub t0: f64,
    /// Duration of the transition (s), > 0.
    pub duration: f64,
}

impl SmoothStep {
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("from", &self.from, false)?;
        check_vec3("to", &self.to, false)?;
        check_finite("yaw_from", self.yaw_from)?;
        check_finite("yaw_to", self.yaw_to)?;
        check_non_negative("t0", self.t0)?;
        check_positive("duration", self.duration)?;
        Ok(())
    }
}

impl Trajectory for SmoothStep {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        let s = smoothstep9((t - self.t0) / self.duration);
        let d = self.to - self.from;
        let dy = self.yaw_to - self.yaw_from;
        let k = 1.0 / self.duration;
        FlatReference {
            p: self.from + d * s[0],
            v: d * (s[1] * k),
            a: d * (s[2] * k * k),
            j: d * (s[3] * k.powi(3)),
            s: d * (s[4] * k.powi(4)),
            yaw: self.yaw_from + dy * s[0],
            yaw_rate: dy * s[1] * k,
            yaw_acc: dy * s[2] * k * k,
        }
    }
    fn duration(&self) -> f64 {
        self.t0 + self.duration
    }
    fn same_as(&self, other: &Self) -> bool {
        self == other
    }
}

/// A phase `θ(t)` whose rate ramps from 0 to `rate` over `ramp` seconds by [`smoothstep9`]
/// (`ramp = 0`: constant rate from the start). Gives `θ` and its first four derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampedPhase {
    /// Final phase rate (rad/s).
    pub rate: f64,
    /// Ramp duration (s), ≥ 0.
    pub ramp: f64,
    /// Phase at `t = 0` (rad).
    pub phase0: f64,
}

impl RampedPhase {
    /// `[θ, θ̇, θ̈, θ⃛, θ⁗]` at time `t` (t < 0 is held at t = 0).
    pub fn eval(&self, t: f64) -> [f64; 5] {
        let t = t.max(0.0);
        if self.ramp <= 0.0 {
            return [self.phase0 + self.rate * t, self.rate, 0.0, 0.0, 0.0];
        }
        let tau = t / self.ramp;
        let s = smoothstep9(tau);
        let k = 1.0 / self.ramp;
        [
            self.phase0 + self.rate * self.ramp * smoothstep9_integral(tau),
            self.rate * s[0],
            self.rate * s[1] * k,
            self.rate * s[2] * k * k,
            self.rate * s[3] * k.powi(3),
        ]
    }
}

/// Position derivatives to snap of a curve `c(θ(t))` from its θ-derivatives `c⁽ⁿ⁾(θ)`, n = 0..4,
/// and the phase derivatives (Faà di Bruno's formula).
fn chain(c: &[Vector3<f64>; 5], th: &[f64; 5]) -> [Vector3<f64>; 5] {
    let (t1, t2, t3, t4) = (th[1], th[2], th[3], th[4]);
    [
        c[0],
        c[1] * t1,
        c[2] * (t1 * t1) + c[1] * t2,
        c[3] * t1.powi(3) + c[2] * (3.0 * t1 * t2) + c[1] * t3,
        c[4] * t1.powi(4) + c[3] * (6.0 * t1 * t1 * t2) + c[2] * (3.0 * t2 * t2 + 4.0 * t1 * t3) + c[1] * t4,
    ]
}

/// The flat reference of `center + c(θ(t))` with constant `yaw`, from the phase derivatives
/// `th` and `curve(θ, n)` = the n-th θ-derivative of `c`.
fn phase_curve(
    center: &Vector3<f64>,
    yaw: f64,
    th: &[f64; 5],
    curve: impl Fn(f64, i32) -> Vector3<f64>,
) -> FlatReference {
    let c: [Vector3<f64>; 5] = std::array::from_fn(|n| curve(th[0], n as i32));
    let d = chain(&c, th);
    FlatReference { p: center + d[0], v: d[1], a: d[2], j: d[3], s: d[4], yaw, ..Default::default() }
}

/// n-th derivative of `sin(kθ)` in θ.
fn dsin(k: f64, th: f64, n: i32) -> f64 {
    k.powi(n) * (k * th + n as f64 * std::f64::consts::FRAC_PI_2).sin()
}

/// A horizontal circle of radius `radius` about `center`, counter-clockwise seen from above,
/// `p = c + r [cos θ, sin θ, 0]`, with the phase rate ramped in smoothly ([`RampedPhase`]).
/// With `ramp = 0` it is RotorPy's `CircularTraj` (Folk et al., 2023).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre (m).
    pub center: Vector3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Period once at full speed (s), > 0.
    pub period: f64,
    /// Ramp-in duration of the angular rate (s), ≥ 0.
    pub ramp: f64,
    /// Constant heading (rad).
    pub yaw: f64,
}

impl Circle {
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("center", &self.center, false)?;
        check_positive("radius", self.radius)?;
        check_positive("period", self.period)?;
        check_non_negative("ramp", self.ramp)?;
        check_finite("yaw", self.yaw)?;
        Ok(())
    }
    fn phase(&self) -> RampedPhase {
        RampedPhase { rate: std::f64::consts::TAU / self.period, ramp: self.ramp, phase0: 0.0 }
    }
}

impl Trajectory for Circle {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        let r = self.radius;
        phase_curve(&self.center, self.yaw, &self.phase().eval(t), |th, n| {
            // cos θ = sin(θ + π/2)
            Vector3::new(r * dsin(1.0, th + std::f64::consts::FRAC_PI_2, n), r * dsin(1.0, th, n), 0.0)
        })
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
    fn same_as(&self, other: &Self) -> bool {
        self == other
    }
}

/// A figure-eight (lemniscate of Gerono) about `center`:
/// `p = c + [a sin θ, (b/2) sin 2θ, (h/2) sin 2θ]`, phase ramped in as for [`Circle`]. One loop
/// of θ traces both lobes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureEight {
    /// Centre (m).
    pub center: Vector3<f64>,
    /// Half-length along x (m), > 0.
    pub a: f64,
    /// Width along y (m), > 0: the lobes reach `±b/2`.
    pub b: f64,
    /// Vertical excursion (m), ≥ 0: z reaches `±h/2`.
    pub h: f64,
    /// Period of a full eight at full speed (s), > 0.
    pub period: f64,
    /// Ramp-in duration (s), ≥ 0.
    pub ramp: f64,
    /// Constant heading (rad).
    pub yaw: f64,
}

impl FigureEight {
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("center", &self.center, false)?;
        check_positive("a", self.a)?;
        check_positive("b", self.b)?;
        check_non_negative("h", self.h)?;
        check_positive("period", self.period)?;
        check_non_negative("ramp", self.ramp)?;
        check_finite("yaw", self.yaw)?;
        Ok(())
    }
}

impl Trajectory for FigureEight {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        let th =
            RampedPhase { rate: std::f64::consts::TAU / self.period, ramp: self.ramp, phase0: 0.0 }.eval(t);
        phase_curve(&self.center, self.yaw, &th, |th, n| {
            Vector3::new(
                self.a * dsin(1.0, th, n),
                0.5 * self.b * dsin(2.0, th, n),
                0.5 * self.h * dsin(2.0, th, n),
            )
        })
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
    fn same_as(&self, other: &Self) -> bool {
        self == other
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Central differences of each level against the next, at several times including ramp
    /// interiors and the ramp joint.
    fn check_derivatives<T: Trajectory<Output = FlatReference>>(tr: &T, times: &[f64]) {
        let h = 1e-5;
        for &t in times {
            let (m, z, p) = (tr.eval(t - h), tr.eval(t), tr.eval(t + h));
            let fd = |a: Vector3<f64>, b: Vector3<f64>| (b - a) / (2.0 * h);
            let scale = 1.0 + z.s.norm();
            assert_relative_eq!(fd(m.p, p.p), z.v, epsilon = 1e-7 * scale);
            assert_relative_eq!(fd(m.v, p.v), z.a, epsilon = 1e-7 * scale);
            assert_relative_eq!(fd(m.a, p.a), z.j, epsilon = 1e-6 * scale);
            assert_relative_eq!(fd(m.j, p.j), z.s, epsilon = 1e-5 * scale);
            assert_relative_eq!((p.yaw - m.yaw) / (2.0 * h), z.yaw_rate, epsilon = 1e-7);
            assert_relative_eq!((p.yaw_rate - m.yaw_rate) / (2.0 * h), z.yaw_acc, epsilon = 1e-6);
        }
    }

    #[test]
    fn smoothstep_boundary_values() {
        let s0 = smoothstep9(0.0);
        let s1 = smoothstep9(1.0 - 1e-12);
        assert_relative_eq!(s1[0], 1.0, epsilon = 1e-9);
        for k in 1..5 {
            assert_relative_eq!(s0[k], 0.0);
            assert!(s1[k].abs() < 1e-6, "derivative {k} at 1: {}", s1[k]);
        }
        // Symmetry σ(τ) + σ(1 − τ) = 1 and the integral's value at 1 is 1/2.
        assert_relative_eq!(smoothstep9(0.3)[0] + smoothstep9(0.7)[0], 1.0, epsilon = 1e-12);
        assert_relative_eq!(smoothstep9_integral(1.0), 0.5, epsilon = 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let step = SmoothStep {
            from: Vector3::new(0.0, 0.0, 1.0),
            to: Vector3::new(2.0, -1.0, 2.0),
            yaw_from: 0.0,
            yaw_to: 1.0,
            t0: 0.5,
            duration: 2.0,
        };
        check_derivatives(&step, &[0.7, 1.5, 2.3]);
        let circle =
            Circle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.5, period: 6.0, ramp: 2.0, yaw: 0.0 };
        check_derivatives(&circle, &[0.3, 1.0, 1.9, 2.0, 3.7]);
        let eight = FigureEight {
            center: Vector3::zeros(),
            a: 2.0,
            b: 1.5,
            h: 0.4,
            period: 8.0,
            ramp: 3.0,
            yaw: 0.2,
        };
        check_derivatives(&eight, &[0.2, 1.4, 2.9, 5.0]);
    }

    #[test]
    fn circle_geometry_and_speed() {
        let c = Circle { center: Vector3::new(1.0, 0.0, 1.0), radius: 1.5, period: 6.0, ramp: 0.0, yaw: 0.0 };
        for &t in &[0.0, 1.3, 4.4] {
            let r = c.eval(t);
            assert_relative_eq!((r.p - c.center).norm(), 1.5, epsilon = 1e-12);
            assert_relative_eq!(r.v.norm(), 1.5 * std::f64::consts::TAU / 6.0, epsilon = 1e-12);
            // Centripetal acceleration v²/r toward the centre.
            assert_relative_eq!(
                r.a,
                -(r.p - c.center) * (std::f64::consts::TAU / 6.0).powi(2),
                epsilon = 1e-12
            );
        }
        // With a ramp it starts at rest and reaches full rate after the ramp.
        let c2 = Circle { ramp: 2.0, ..c };
        assert_relative_eq!(c2.eval(0.0).v.norm(), 0.0);
        assert_relative_eq!(c2.eval(2.5).v.norm(), 1.5 * std::f64::consts::TAU / 6.0, epsilon = 1e-12);
    }

    #[test]
    fn figure_eight_crosses_center_and_step_lands() {
        let e = FigureEight {
            center: Vector3::new(0.0, 0.0, 1.0),
            a: 2.0,
            b: 1.0,
            h: 0.0,
            period: 8.0,
            ramp: 0.0,
            yaw: 0.0,
        };
        assert_relative_eq!(e.eval(4.0).p, e.center, epsilon = 1e-12);
        assert_relative_eq!(e.eval(2.0).p.x, 2.0, epsilon = 1e-12);
        let s = SmoothStep {
            from: Vector3::zeros(),
            to: Vector3::new(1.0, 2.0, 3.0),
            yaw_from: 0.0,
            yaw_to: 0.0,
            t0: 1.0,
            duration: 2.0,
        };
        assert_relative_eq!(s.eval(0.5).p, Vector3::zeros());
        assert_relative_eq!(s.eval(3.5).p, Vector3::new(1.0, 2.0, 3.0));
        assert_relative_eq!(s.eval(2.0).p, Vector3::new(0.5, 1.0, 1.5), epsilon = 1e-12);
    }
}
