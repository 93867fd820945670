//! References for a multirotor carrying a point-mass load on a cable (the vocabulary is
//! [`hitch_core::slung`]): load trajectories with derivatives to the 6th order, and the
//! differential flatness map of Sreenath, Lee & Kumar (*Geometric control and differential
//! flatness of a quadrotor UAV with a cable-suspended load*, CDC 2013, Sec. III; "the paper"),
//! whose flat outputs are the load's position and the vehicle's yaw.
//!
//! The map itself is [`hitch_core::slung::load_nominal`] (the geometric load controller in
//! `hitch-control` uses it too), re-exported here with its parameter and result types; its
//! docs state the equations.
//!
//! Trajectories ([`LoadStep`], [`LoadCircle`], [`LoadFigureEight`]) give the load's position to
//! its 6th derivative in closed form; phases ramp their rate in with a degree-13 smoothstep whose
//! first six derivatives vanish at both ends, so the load's 6th derivative (and hence the nominal
//! torque) is continuous. [`AsLoad`] turns any [`FlatReference`] trajectory into load
//! references (the 5th and 6th derivatives zero), [`AsFlat`] a load trajectory into flat
//! references (shifted, e.g. to the vehicle above the load).
//!
//! ```
//! use hitch_core::slung::LoadReference;
//! use hitch_trajectory::load::{LoadVehicle, load_nominal};
//! use nalgebra::Vector3;
//!
//! // A load held still hangs straight below the vehicle, which carries both weights.
//! let v = LoadVehicle { quad_mass: 1.0, load_mass: 0.2, cable_length: 0.5, gravity: 9.81,
//!                       inertia: Vector3::new(0.01, 0.01, 0.02) };
//! let n = load_nominal(&v, &LoadReference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0)).unwrap();
//! assert!((n.vehicle.p_w - Vector3::new(0.0, 0.0, 1.5)).norm() < 1e-12);
//! assert!((n.thrust - 1.2 * 9.81).abs() < 1e-12 && (n.tension - 0.2 * 9.81).abs() < 1e-12);
//! ```

use hitch_core::error::{check_finite, check_non_negative, check_positive, check_vec3};
use hitch_core::jet::{Jet, Jet1, Jet3};
use hitch_core::slung::LoadReference;
use hitch_core::{FlatReference, ParamError, Trajectory};
use nalgebra::Vector3;

/// The flatness map lives in `hitch-core` (the geometric load controller uses it too).
pub use hitch_core::slung::{LoadNominal, LoadVehicle, load_nominal};

/// Coefficients of `τ^k` of the degree-13 smoothstep `σ(τ) = τ⁷ Σ_{k=0}^{6} C(6+k,k) C(13,6−k)
/// (−τ)^k`: `σ(0) = 0`, `σ(1) = 1`, derivatives 1 to 6 zero at both ends.
const SMOOTH13: [f64; 14] =
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1716.0, -9009.0, 20020.0, -24024.0, 16380.0, -6006.0, 924.0];

/// The degree-13 smoothstep `σ(τ)` (coefficients above) and its first six derivatives in `τ`, clamped outside `[0, 1]`.
pub fn smoothstep13(tau: f64) -> [f64; 7] {
    if tau <= 0.0 {
        return [0.0; 7];
    }
    if tau >= 1.0 {
        let mut out = [0.0; 7];
        out[0] = 1.0;
        return out;
    }
    std::array::from_fn(|d| {
        // Horner on Σ_{k ≥ d} c_k k!/(k−d)! τ^(k−d).
        let mut acc = 0.0;
        for k in (d..SMOOTH13.len()).rev() {
            let fall: f64 = (0..d).map(|m| (k - m) as f64).product();
            acc = acc * tau + SMOOTH13[k] * fall;
        }
        acc
    })
}

/// `∫₀^τ σ` for the phase ramp (`= 1/2` at `τ = 1`; continued linearly beyond).
fn smoothstep13_integral(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    let mut acc = 0.0;
    for k in (0..SMOOTH13.len()).rev() {
        acc = acc * t + SMOOTH13[k] / (k + 1) as f64;
    }
    acc * t + (tau - 1.0).max(0.0)
}

/// A phase `θ(t)` whose rate ramps from 0 to `rate` over `ramp` seconds by [`smoothstep13`],
/// as a jet `[θ, θ̇, …, θ⁽⁶⁾]`.
fn phase(rate: f64, ramp: f64, t: f64) -> Jet1<7> {
    let t = t.max(0.0);
    if ramp <= 0.0 {
        let mut d = [0.0; 7];
        d[0] = rate * t;
        d[1] = rate;
        return Jet::from_derivatives(d);
    }
    let tau = t / ramp;
    let s = smoothstep13(tau);
    let mut d = [0.0; 7];
    d[0] = rate * ramp * smoothstep13_integral(tau);
    for k in 1..7 {
        d[k] = rate * s[k - 1] / ramp.powi(k as i32 - 1);
    }
    Jet::from_derivatives(d)
}

fn reference(x: Jet3<7>, yaw: f64) -> LoadReference {
    LoadReference { x: x.derivatives(), yaw: [yaw, 0.0, 0.0] }
}

/// A load step from `from` to `to` over `duration` seconds from `t0`, shaped by
/// [`smoothstep13`] (at rest at both ends to the 6th derivative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadStep {
    /// Start (m).
    pub from: Vector3<f64>,
    /// End (m).
    pub to: Vector3<f64>,
    /// Start time (s).
    pub t0: f64,
    /// Duration (s), > 0.
    pub duration: f64,
    /// Vehicle heading (rad).
    pub yaw: f64,
}

impl LoadStep {
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("from", &self.from, false)?;
        check_vec3("to", &self.to, false)?;
        check_finite("t0", self.t0)?;
        check_positive("duration", self.duration)?;
        check_finite("yaw", self.yaw)?;
        Ok(())
    }
}

impl Trajectory for LoadStep {
    type Output = LoadReference;
    fn eval(&self, t: f64) -> LoadReference {
        let s = smoothstep13((t - self.t0) / self.duration);
        let d = self.to - self.from;
        let mut x: [Vector3<f64>; 7] = std::array::from_fn(|k| d * (s[k] / self.duration.powi(k as i32)));
        x[0] += self.from;
        LoadReference { x, yaw: [self.yaw, 0.0, 0.0] }
    }
    fn duration(&self) -> f64 {
        self.t0 + self.duration
    }
}

/// A horizontal circle of the load, `x_L = c + r [cos θ, sin θ, 0]`, counter-clockwise seen from
/// above, its phase rate ramped in over `ramp` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadCircle {
    /// Centre (m).
    pub center: Vector3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Speed once ramped in (m/s), > 0.
    pub speed: f64,
    /// Ramp-in (s), ≥ 0.
    pub ramp: f64,
    /// Vehicle heading (rad).
    pub yaw: f64,
}

impl LoadCircle {
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("center", &self.center, false)?;
        check_positive("radius", self.radius)?;
        check_positive("speed", self.speed)?;
        check_non_negative("ramp", self.ramp)?;
        check_finite("yaw", self.yaw)?;
        Ok(())
    }
}

impl Trajectory for LoadCircle {
    type Output = LoadReference;
    fn eval(&self, t: f64) -> LoadReference {
        let th = phase(self.speed / self.radius, self.ramp, t);
        let (s, c) = th.sin_cos();
        let x = Jet3::from_components(&c.scale(self.radius), &s.scale(self.radius), &Jet::constant(0.0))
            + Jet::constant(self.center);
        reference(x, self.yaw)
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// A figure-eight of the load (lemniscate of Gerono), `x_L = c + [a sin θ, (b/2) sin 2θ,
/// (h/2) sin 2θ]`, one loop of `θ` per `period` once ramped in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadFigureEight {
    /// Centre (m).
    pub center: Vector3<f64>,
    /// Half-length along x (m), > 0.
    pub a: f64,
    /// Width along y (m), > 0.
    pub b: f64,
    /// Vertical excursion (m), ≥ 0.
    pub h: f64,
    /// Period (s), > 0.
    pub period: f64,
    /// Ramp-in (s), ≥ 0.
    pub ramp: f64,
    /// Vehicle heading (rad).
    pub yaw: f64,
}

impl LoadFigureEight {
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

impl Trajectory for LoadFigureEight {
    type Output = LoadReference;
    fn eval(&self, t: f64) -> LoadReference {
        let th = phase(std::f64::consts::TAU / self.period, self.ramp, t);
        let s1 = th.sin();
        let s2 = th.scale(2.0).sin();
        let x = Jet3::from_components(&s1.scale(self.a), &s2.scale(0.5 * self.b), &s2.scale(0.5 * self.h))
            + Jet::constant(self.center);
        reference(x, self.yaw)
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// Any [`FlatReference`] trajectory as a load trajectory (5th and 6th derivatives zero; see
/// [`LoadReference::from_flat`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsLoad<T>(pub T);

impl<T: Trajectory<Output = FlatReference>> Trajectory for AsLoad<T> {
    type Output = LoadReference;
    fn eval(&self, t: f64) -> LoadReference {
        LoadReference::from_flat(&self.0.eval(t))
    }
    fn duration(&self) -> f64 {
        self.0.duration()
    }
}

/// A load trajectory as a [`FlatReference`] trajectory shifted by `offset` (e.g. the vehicle's
/// reference above a hanging load, `offset = l e₃`, for a controller that flies the vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsFlat<T> {
    /// The load trajectory.
    pub load: T,
    /// Added to the position (m).
    pub offset: Vector3<f64>,
}

impl<T: Trajectory<Output = LoadReference>> Trajectory for AsFlat<T> {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        let mut r = self.load.eval(t).flat();
        r.p += self.offset;
        r
    }
    fn duration(&self) -> f64 {
        self.load.duration()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use hitch_core::flatness::FlatnessError;

    fn vehicle() -> LoadVehicle {
        LoadVehicle {
            quad_mass: 1.0,
            load_mass: 0.2,
            cable_length: 0.5,
            gravity: 9.81,
            inertia: Vector3::new(0.01, 0.012, 0.02),
        }
    }

    /// Central differences of each derivative against the next.
    fn check_derivatives<T: Trajectory<Output = LoadReference>>(tr: &T, times: &[f64]) {
        let h = 1e-5;
        for &t in times {
            let (m, z, p) = (tr.eval(t - h), tr.eval(t), tr.eval(t + h));
            for k in 0..6 {
                let fd = (p.x[k] - m.x[k]) / (2.0 * h);
                let scale = 1.0 + z.x[k + 1].norm() + z.x[6].norm();
                assert_relative_eq!(fd, z.x[k + 1], epsilon = 1e-5 * scale);
            }
        }
    }

    #[test]
    fn smoothstep13_is_a_c6_step() {
        let a = smoothstep13(1e-12);
        let b = smoothstep13(1.0 - 1e-12);
        assert_relative_eq!(b[0], 1.0, epsilon = 1e-9);
        for k in 1..7 {
            assert!(a[k].abs() < 1e-4 && b[k].abs() < 1e-4, "derivative {k}: {} {}", a[k], b[k]);
        }
        assert_relative_eq!(smoothstep13(0.3)[0] + smoothstep13(0.7)[0], 1.0, epsilon = 1e-12);
        assert_relative_eq!(smoothstep13_integral(1.0), 0.5, epsilon = 1e-12);
        // The integral's derivative is σ.
        let h = 1e-6;
        let fd = (smoothstep13_integral(0.4 + h) - smoothstep13_integral(0.4 - h)) / (2.0 * h);
        assert_relative_eq!(fd, smoothstep13(0.4)[0], epsilon = 1e-8);
    }

    #[test]
    fn trajectories_have_consistent_derivatives() {
        let step = LoadStep {
            from: Vector3::new(0.0, 0.0, 1.0),
            to: Vector3::new(1.0, -0.5, 1.5),
            t0: 1.0,
            duration: 2.0,
            yaw: 0.0,
        };
        step.validate().unwrap();
        check_derivatives(&step, &[1.3, 2.0, 2.7]);
        let circle =
            LoadCircle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.0, speed: 1.0, ramp: 2.0, yaw: 0.0 };
        circle.validate().unwrap();
        check_derivatives(&circle, &[0.5, 1.9, 3.0]);
        // At full speed the circle is a circle: radius and speed as asked.
        let r = circle.eval(10.0);
        assert_relative_eq!((r.x[0] - circle.center).norm(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(r.x[1].norm(), 1.0, epsilon = 1e-12);
        let eight = LoadFigureEight {
            center: Vector3::new(0.0, 0.0, 1.5),
            a: 1.5,
            b: 1.0,
            h: 0.2,
            period: 5.0,
            ramp: 3.0,
            yaw: 0.0,
        };
        eight.validate().unwrap();
        check_derivatives(&eight, &[0.7, 2.5, 4.0, 6.0]);
        assert_eq!(LoadCircle { radius: -1.0, ..circle }.validate().unwrap_err().field, "radius");
    }

    /// The nominal satisfies both bodies' Newton laws and the cable constraint, with the tension
    /// solved from the load alone, and the attitude carries the thrust.
    #[test]
    fn nominal_satisfies_the_equations_of_motion() {
        let v = vehicle();
        let eight = LoadFigureEight {
            center: Vector3::new(0.0, 0.0, 1.5),
            a: 1.5,
            b: 1.0,
            h: 0.3,
            period: 4.0,
            ramp: 2.0,
            yaw: 0.4,
        };
        let ge3 = Vector3::new(0.0, 0.0, v.gravity);
        for t in [0.5, 2.2, 3.7, 5.1] {
            let r = eight.eval(t);
            let n = load_nominal(&v, &r).unwrap();
            // Cable: |x_L − x_Q| = l, q unit.
            assert_relative_eq!((r.x[0] - n.vehicle.p_w).norm(), v.cable_length, epsilon = 1e-12);
            assert_relative_eq!(n.q[0].norm(), 1.0, epsilon = 1e-12);
            // Load: m_L ẍ_L = −m_L g e₃ − T q.
            assert_relative_eq!(
                r.x[2] * v.load_mass,
                -ge3 * v.load_mass - n.q[0] * n.tension,
                epsilon = 1e-12
            );
            // Vehicle: m_Q ẍ_Q = f R e₃ − m_Q g e₃ + T q.
            let rot = n.vehicle.q_wb.to_rotation_matrix().into_inner();
            let lhs = n.vehicle_acc * v.quad_mass;
            let rhs = rot.column(2) * n.thrust - ge3 * v.quad_mass + n.q[0] * n.tension;
            assert_relative_eq!(lhs, rhs, epsilon = 1e-10);
            // The reduced model's cable equation (Santos eq. 21, ENU): m_Q l ω̇ = −q × F.
            let f = rot.column(2) * n.thrust;
            assert_relative_eq!(n.w_dot * (v.quad_mass * v.cable_length), -n.q[0].cross(&f), epsilon = 1e-9);
            // Heading: the body x axis points at ψ horizontally.
            let x = rot.column(0);
            assert_relative_eq!(x.y.atan2(x.x), 0.4, epsilon = 1e-12);
        }
    }

    /// Rates by finite differences of the nominal along time.
    #[test]
    fn nominal_rates_match_finite_differences() {
        let v = vehicle();
        let circle =
            LoadCircle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.0, speed: 2.0, ramp: 1.5, yaw: 0.0 };
        let h = 1e-5;
        for t in [0.8, 2.5] {
            let (m, z, p) = (
                load_nominal(&v, &circle.eval(t - h)).unwrap(),
                load_nominal(&v, &circle.eval(t)).unwrap(),
                load_nominal(&v, &circle.eval(t + h)).unwrap(),
            );
            assert_relative_eq!((p.vehicle.p_w - m.vehicle.p_w) / (2.0 * h), z.vehicle.v_w, epsilon = 1e-8);
            assert_relative_eq!((p.q[1] - m.q[1]) / (2.0 * h), z.q[2], epsilon = 1e-7);
            assert_relative_eq!((p.thrust - m.thrust) / (2.0 * h), z.thrust_jet[1], epsilon = 1e-6);
            assert_relative_eq!((p.vehicle.w_b - m.vehicle.w_b) / (2.0 * h), z.dw_b, epsilon = 1e-6);
            // Ṙ = R [Ω]×.
            let (rm, rp) = (m.vehicle.q_wb.to_rotation_matrix(), p.vehicle.q_wb.to_rotation_matrix());
            let rdot = (rp.into_inner() - rm.into_inner()) / (2.0 * h);
            let rz = z.vehicle.q_wb.to_rotation_matrix().into_inner();
            assert_relative_eq!(rdot, rz * hitch_core::so3::hat(&z.vehicle.w_b), epsilon = 1e-7);
        }
    }

    #[test]
    fn a_falling_load_has_no_cable_direction() {
        let mut r = LoadReference::hover(Vector3::zeros(), 0.0);
        r.x[2] = Vector3::new(0.0, 0.0, -9.81);
        assert!(matches!(load_nominal(&vehicle(), &r), Err(FlatnessError::ZeroThrust(_))));
    }
}
