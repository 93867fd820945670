//! Platform motions for the tethered plant ([`crate::tether`]): exogenous poses with their
//! derivatives to the 4th order ([`hitch_core::tether::PlatformMotion`]).
//!
//! - [`AtRest`]: a platform that does not move;
//! - [`RectanglePatrol`]: a ground vehicle driving the perimeter of a rectangle at constant
//!   speed, turning its corners with a heading profile that is C⁴ (the paper's patrol task,
//!   Tognon & Franchi 2017, Sec. 5);
//! - [`ShipDeck`]: a deck moving ahead at constant speed while it heaves, rolls and pitches
//!   sinusoidally.
//!
//! Every derivative is analytic (through [`hitch_core::jet`]); the tests check them against
//! finite differences of the pose. Users add their own by implementing the trait.
//!
//! ```
//! use hitch_core::tether::PlatformMotion;
//! use hitch_dynamics::platform::RectanglePatrol;
//! let patrol = RectanglePatrol::paper();
//! let s = patrol.state(10.0);
//! assert!((s.p_w[1].norm() - patrol.speed).abs() < 1e-12); // constant speed
//! ```

use hitch_core::ParamError;
use hitch_core::jet::{Jet, Jet1, Jet3, Jet33};
use hitch_core::lanes::Real;
use hitch_core::tether::{ORDER, PlatformMotion, PlatformState, same_motion};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;

/// A platform at rest at `p_w` with attitude `q_wc`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtRest {
    /// Position of the winch (m, world).
    pub p_w: Vector3<f64>,
    /// Attitude.
    pub q_wc: UnitQuaternion<f64>,
}

impl Default for AtRest {
    fn default() -> Self {
        Self { p_w: Vector3::zeros(), q_wc: UnitQuaternion::identity() }
    }
}

impl PlatformMotion for AtRest {
    fn state(&self, _t: f64) -> PlatformState {
        PlatformState::at_rest(self.p_w, self.q_wc)
    }
    fn name(&self) -> &'static str {
        "at_rest"
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn same_as(&self, other: &dyn PlatformMotion) -> bool {
        same_motion(self, other)
    }
}

/// The degree-9 smooth step `S(x) = 126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹` on `[0, 1]`: `S(0) = 0`,
/// `S(1) = 1`, its first four derivatives zero at both ends (C⁴ when joined to constants).
/// Coefficients of `x⁰ … x⁹`.
const SMOOTH_STEP9: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];

/// The turn's heading `(π/2) S(τ / T_c)` and its first four derivatives in `τ`, each as the
/// coefficients of a polynomial in `y = τ / T_c − 1/2` (`y⁰ … y⁹`): row `j` is
/// `(π/2) S⁽ʲ⁾(1/2 + y) / T_cʲ`. About the turn's middle the terms are small (`|y| ≤ 1/2`, `S` odd
/// about it), where in `x` they are up to a hundred times their sum and cancel. The shifted
/// coefficients are exact: integers times powers of two.
fn heading_polynomials(corner_time: f64) -> [[f64; 10]; ORDER] {
    let binomial = |k: usize, j: usize| (0..j).fold(1.0, |b, i| b * (k - i) as f64 / (i + 1) as f64);
    let shifted: [f64; 10] = std::array::from_fn(|j| {
        (j..10).map(|k| SMOOTH_STEP9[k] * binomial(k, j) * 0.5f64.powi((k - j) as i32)).sum()
    });
    let mut rows = [[0.0; 10]; ORDER];
    let mut c = shifted.map(|v| v * FRAC_PI_2);
    for row in &mut rows {
        *row = c;
        // d/dτ of Σ c_k y^k with y = τ / T_c − 1/2.
        c = std::array::from_fn(|k| if k < 9 { c[k + 1] * (k + 1) as f64 / corner_time } else { 0.0 });
    }
    rows
}

/// `Σ c_k x^k` by Horner's rule.
#[inline]
fn horner(c: &[f64; 10], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * x + ck)
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` (Newton on the Legendre polynomial).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// A ground vehicle driving the perimeter of a rectangle (counter-clockwise seen from above)
/// at constant speed, the platform frame's `x` axis along its heading, `z` up.
///
/// Each corner is a quarter turn over `corner_time` with heading
/// `ψ(τ) = ψ_k + (π/2) S(τ / corner_time)` with the degree-9 smooth step `S(x) = 126x⁵ − 420x⁶ +
/// 540x⁷ − 315x⁸ + 70x⁹` (its first four derivatives zero at both ends): heading and therefore the
/// velocity are C⁴, so the position is C⁵. A corner displaces the vehicle by `(D, D)` in the
/// local frame of the edge, `D = v T_c ∫₀¹ cos(π/2 S(x)) dx`, so the straight parts are the
/// rectangle's sides shortened by `2D` and the path stays inside the rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct RectanglePatrol {
    /// The rectangle's first corner (m, world); the vehicle starts in the middle of the first
    /// side, heading along `+x`.
    pub corner: Vector3<f64>,
    /// Side along `x` (m).
    pub length_x: f64,
    /// Side along `y` (m).
    pub length_y: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Duration of each quarter turn (s).
    pub corner_time: f64,
    /// The local displacement of one corner along each of its two edges, `D` (m).
    corner_cut: f64,
    /// Chebyshev coefficients of the turn's displacement (x and y) on each of
    /// [`TURN_PIECES`] equal pieces of `[0, corner_time]`, from Gauss–Legendre quadrature at the
    /// Chebyshev nodes when built: evaluating it is then a short Clenshaw sum instead of a
    /// quadrature per call (the harness asks for the platform's state twice per physics step).
    /// One expansion over the whole turn needs degree 40 to reach round-off (its coefficients
    /// shrink by about 0.42 per degree); a quarter of it needs 16.
    cheb: [[[f64; 2]; CHEB_DEGREE + 1]; TURN_PIECES],
    /// [`heading_polynomials`] of `corner_time`.
    heading: [[f64; 10]; ORDER],
    /// The four sides in the order flown, and the lap time (s): fixed when built, so a call
    /// does no trigonometry on a straight.
    sides: [Side; 4],
    lap_time: f64,
    /// Time from the start of side 0 to its middle, where the patrol starts (s).
    t_start: f64,
}

/// One side of the patrol: its straight part, then the quarter turn at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Side {
    /// Heading `ψ_k` (rad) and as a rotation about `z` and a quaternion.
    psi: f64,
    rz: Rotation3<f64>,
    q: UnitQuaternion<f64>,
    /// Direction of the straight part (world).
    u: Vector3<f64>,
    /// Where the straight part and the turn start (m, world).
    start: Vector3<f64>,
    turn_start: Vector3<f64>,
    /// Duration of the straight part (s).
    t_straight: f64,
}

/// Degree of the Chebyshev expansion of a turn's displacement on each piece (its error is at
/// round-off: tested against the quadrature).
const CHEB_DEGREE: usize = 16;

/// Pieces of a turn with their own Chebyshev expansion.
const TURN_PIECES: usize = 4;

/// `v ∫₀^τ (cos, sin)(π/2 S(s/T)) ds` by `n`-point Gauss–Legendre quadrature.
fn turn_integral(nodes: &[(f64, f64)], speed: f64, corner_time: f64, tau: f64) -> [f64; 2] {
    let h = 0.5 * tau;
    let (mut cx, mut cy) = (0.0, 0.0);
    for (x, w) in nodes {
        let u = h * (x + 1.0) / corner_time;
        let s = u * u * u * u * u * (126.0 + u * (-420.0 + u * (540.0 + u * (-315.0 + 70.0 * u))));
        let (sn, cs) = (FRAC_PI_2 * s).sin_cos();
        cx += cs * w;
        cy += sn * w;
    }
    [cx * h * speed, cy * h * speed]
}

impl RectanglePatrol {
    /// A rectangle with corner `corner`, sides `length_x × length_y`, speed `speed` and quarter
    /// turns of `corner_time`. Errors name the field when a length, the speed or the turn time
    /// is not positive, or when the turns do not fit in the sides.
    pub fn new(
        corner: Vector3<f64>,
        length_x: f64,
        length_y: f64,
        speed: f64,
        corner_time: f64,
    ) -> Result<Self, ParamError> {
        for (name, v, unit) in [
            ("length_x", length_x, "m"),
            ("length_y", length_y, "m"),
            ("speed", speed, "m/s"),
            ("corner_time", corner_time, "s"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError::new(name, v, format!("a finite number > 0 ({unit})")));
            }
        }
        let nodes = gauss_legendre(24);
        // Chebyshev interpolation on each piece: values at the n Chebyshev points of the first
        // kind, coefficients by the discrete cosine transform.
        let n = CHEB_DEGREE + 1;
        let piece = corner_time / TURN_PIECES as f64;
        let cheb = std::array::from_fn(|i| {
            let vals: [[f64; 2]; CHEB_DEGREE + 1] = std::array::from_fn(|j| {
                let x = (std::f64::consts::PI * (j as f64 + 0.5) / n as f64).cos();
                turn_integral(&nodes, speed, corner_time, piece * (i as f64 + 0.5 * (x + 1.0)))
            });
            std::array::from_fn(|k| {
                let f = if k == 0 { 1.0 } else { 2.0 } / n as f64;
                let mut c = [0.0; 2];
                for (j, v) in vals.iter().enumerate() {
                    let w = (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / n as f64).cos();
                    c[0] += f * w * v[0];
                    c[1] += f * w * v[1];
                }
                c
            })
        });
        let corner_cut = turn_integral(&nodes, speed, corner_time, corner_time)[0];
        let d = 2.0 * corner_cut;
        let straights = [length_x - d, length_y - d, length_x - d, length_y - d];
        let mut p = corner + Vector3::new(corner_cut, 0.0, 0.0);
        let mut psi = 0.0;
        let sides = straights.map(|len| {
            let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
            let u = rz * Vector3::x();
            let start = p;
            p += u * len;
            let side = Side {
                psi,
                rz,
                q: UnitQuaternion::from_rotation_matrix(&rz),
                u,
                start,
                turn_start: p,
                t_straight: len / speed,
            };
            p += rz * Vector3::new(corner_cut, corner_cut, 0.0);
            psi += FRAC_PI_2;
            side
        });
        let lap_time = straights.iter().sum::<f64>() / speed + 4.0 * corner_time;
        let t_start = 0.5 * straights[0] / speed;
        let s = Self {
            corner,
            length_x,
            length_y,
            speed,
            corner_time,
            corner_cut,
            cheb,
            heading: heading_polynomials(corner_time),
            sides,
            lap_time,
            t_start,
        };
        let shortest = length_x.min(length_y);
        if 2.0 * s.corner_cut > shortest {
            return Err(ParamError::new(
                "corner_time",
                corner_time,
                format!(
                    "at most the time whose turns fit the shorter side ({shortest} m): each turn takes {:.3} m of it at both ends",
                    s.corner_cut
                ),
            ));
        }
        Ok(s)
    }

    /// The patrol of our validation cases: a 4 m × 2 m area (the extent of the paper's Fig. 5b,
    /// read off the plot) at 0.25 m/s with 6 s quarter turns (corners rounded over about 1 m,
    /// as the figure's path is; peak turn rate 0.64 rad/s), starting in the middle of the first
    /// side: one lap in about 41 s of the paper's 50 s task. With 3 s turns (1.3 rad/s) the
    /// vehicle swings round the winch fast enough that the paper's case d (a 0.2 s actuator lag)
    /// errs by 0.66 rad instead of a few hundredths: measured, and the reason for the choice.
    pub fn paper() -> Self {
        Self::new(Vector3::new(-2.0, -1.0, 0.0), 4.0, 2.0, 0.25, 6.0).expect("valid constants")
    }

    /// The displacement `v ∫₀^τ (cos, sin)(π/2 S(s/T_c)) ds` after `τ` of a turn, in the local
    /// frame of the turn's first edge (Clenshaw on the Chebyshev expansion).
    fn corner_integral(&self, tau: f64) -> Vector3<f64> {
        // The piece holding τ, and τ on it mapped to [−1, 1].
        let u = tau / self.corner_time * TURN_PIECES as f64;
        let i = (u.max(0.0) as usize).min(TURN_PIECES - 1);
        let x = 2.0 * (u - i as f64) - 1.0;
        let cheb = &self.cheb[i];
        let (mut b1, mut b2) = ([0.0; 2], [0.0; 2]);
        for c in cheb.iter().skip(1).rev() {
            let b0 = [2.0 * x * b1[0] - b2[0] + c[0], 2.0 * x * b1[1] - b2[1] + c[1]];
            b2 = b1;
            b1 = b0;
        }
        let c0 = cheb[0];
        Vector3::new(x * b1[0] - b2[0] + c0[0], x * b1[1] - b2[1] + c0[1], 0.0)
    }

    /// Duration of one lap (s).
    pub fn lap_time(&self) -> f64 {
        self.lap_time
    }
}

impl PlatformMotion for RectanglePatrol {
    fn state(&self, t: f64) -> PlatformState {
        let v = self.speed;
        // Start in the middle of side 0 (along +x from the corner).
        // rem_euclid, without its fmod in the first two laps (where it is exact: `x` itself, or
        // `x − L` by Sterbenz's lemma).
        let x = t + self.t_start;
        let mut tau = if (0.0..self.lap_time).contains(&x) {
            x
        } else if (self.lap_time..2.0 * self.lap_time).contains(&x) {
            x - self.lap_time
        } else {
            x.rem_euclid(self.lap_time)
        };
        for (k, side) in self.sides.iter().enumerate() {
            if tau < side.t_straight {
                // On the straight: heading constant.
                let mut pw = [Vector3::zeros(); ORDER];
                pw[0] = side.start + side.u * (v * tau);
                pw[1] = side.u * v;
                return PlatformState { p_w: pw, q_wc: side.q, w_c: [Vector3::zeros(); ORDER - 1] };
            }
            tau -= side.t_straight;
            if tau < self.corner_time || k == 3 {
                let tau = tau.min(self.corner_time);
                let y = tau / self.corner_time - 0.5;
                let mut dpsi: [f64; ORDER] = std::array::from_fn(|j| horner(&self.heading[j], y));
                dpsi[0] += side.psi;
                // One sine and cosine, of ψ/2: the attitude's quaternion takes them, and ψ's
                // follow by the double-angle formulas.
                let (sh, ch) = Real::sin_cos(0.5 * dpsi[0]);
                let psi = Jet::from_derivatives(dpsi);
                let (s, c) = psi.sin_cos_from((2.0 * sh * ch, (ch - sh) * (ch + sh)));
                let u = Jet3::from_components(&c, &s, &Jet::constant(0.0));
                let du = u.derivatives();
                let mut pw = [Vector3::zeros(); ORDER];
                pw[0] = side.turn_start + side.rz * self.corner_integral(tau);
                for k in 1..ORDER {
                    pw[k] = du[k - 1] * v;
                }
                let w_c = std::array::from_fn(|k| Vector3::new(0.0, 0.0, dpsi[k + 1]));
                return PlatformState {
                    p_w: pw,
                    q_wc: UnitQuaternion::new_unchecked(Quaternion::new(ch, 0.0, 0.0, sh)),
                    w_c,
                };
            }
            tau -= self.corner_time;
        }
        unreachable!("the lap covers every time")
    }
    fn name(&self) -> &'static str {
        "rectangle_patrol"
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn same_as(&self, other: &dyn PlatformMotion) -> bool {
        same_motion(self, other)
    }
}

/// A sinusoidal motion `A sin(2π t / T + φ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillation {
    /// Amplitude (m or rad).
    pub amplitude: f64,
    /// Period (s).
    pub period: f64,
    /// Phase (rad).
    pub phase: f64,
}

impl Oscillation {
    /// The motion and its derivatives at `t`, as a jet.
    fn jet(&self, t: f64) -> Jet1<ORDER> {
        if self.amplitude == 0.0 {
            return Jet::constant(0.0);
        }
        let w = 2.0 * std::f64::consts::PI / self.period;
        let arg = w * t + self.phase;
        let (s, c) = arg.sin_cos();
        let a = self.amplitude;
        Jet::from_derivatives([a * s, a * w * c, -a * w * w * s, -a * w.powi(3) * c, a * w.powi(4) * s])
    }
}

/// A ship deck: moving ahead along heading `heading` at `speed`, heaving, rolling (about the
/// deck's `x`, along the heading) and pitching (about its `y`): position `p₀ + U t e_ψ +
/// h(t) e₃`, attitude `R_z(ψ) R_y(θ(t)) R_x(r(t))`. The angular velocity `ω_C = (R_Cᵀ Ṙ_C)^∨` and
/// its derivatives come from the jet of `R_C`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipDeck {
    /// Position of the winch at `t = 0` (m, world).
    pub p0: Vector3<f64>,
    /// Heading of the ship (rad, from east, counter-clockwise).
    pub heading: f64,
    /// Forward speed (m/s).
    pub speed: f64,
    /// Heave (m).
    pub heave: Oscillation,
    /// Roll (rad).
    pub roll: Oscillation,
    /// Pitch (rad).
    pub pitch: Oscillation,
}

impl ShipDeck {
    /// A small vessel in a moderate sea, values chosen for our cases (no source: a typical
    /// sea state 3–4 response of a 10–20 m craft): heave ±0.3 m with an 8 s period, roll ±5°
    /// with 10 s, pitch ±2° with 6 s, at rest in the water (speed 0).
    pub fn moderate_sea() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        Self {
            p0: Vector3::zeros(),
            heading: 0.0,
            speed: 0.0,
            heave: Oscillation { amplitude: 0.3, period: 8.0, phase: 0.0 },
            roll: Oscillation { amplitude: 5.0 * deg, period: 10.0, phase: 0.5 },
            pitch: Oscillation { amplitude: 2.0 * deg, period: 6.0, phase: 1.0 },
        }
    }

    /// Check the periods (finite, > 0 where the amplitude is not zero) and the other fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, o) in [("heave", self.heave), ("roll", self.roll), ("pitch", self.pitch)] {
            if !o.amplitude.is_finite() || !o.phase.is_finite() {
                return Err(ParamError::new(name, o.amplitude, "a finite amplitude and phase"));
            }
            if o.amplitude != 0.0 && !(o.period.is_finite() && o.period > 0.0) {
                return Err(ParamError::new(format!("{name}.period"), o.period, "a finite number > 0 (s)"));
            }
        }
        if !(self.speed.is_finite() && self.heading.is_finite() && self.p0.iter().all(|v| v.is_finite())) {
            return Err(ParamError::new("ship_deck", "a non-finite speed, heading or p0", "finite values"));
        }
        Ok(())
    }
}

/// The jet of `R_x(a)` or `R_y(a)` from the jet of the angle.
fn axis_rotation_jet(axis: usize, a: &Jet1<ORDER>) -> Jet33<ORDER> {
    let (s, c) = a.sin_cos();
    Jet(std::array::from_fn(|k| {
        let (sk, ck, one) = (s.0[k], c.0[k], if k == 0 { 1.0 } else { 0.0 });
        match axis {
            0 => Matrix3::new(one, 0.0, 0.0, 0.0, ck, -sk, 0.0, sk, ck),
            _ => Matrix3::new(ck, 0.0, sk, 0.0, one, 0.0, -sk, 0.0, ck),
        }
    }))
}

impl PlatformMotion for ShipDeck {
    fn state(&self, t: f64) -> PlatformState {
        let e = Vector3::new(self.heading.cos(), self.heading.sin(), 0.0);
        let h = self.heave.jet(t).derivatives();
        let mut p_w = [Vector3::zeros(); ORDER];
        for k in 0..ORDER {
            p_w[k] = Vector3::z() * h[k];
        }
        p_w[0] += self.p0 + e * (self.speed * t);
        p_w[1] += e * self.speed;
        let rz = Jet::constant(Rotation3::from_axis_angle(&Vector3::z_axis(), self.heading).into_inner());
        let r = rz
            .mul::<Matrix3<f64>, Matrix3<f64>>(&axis_rotation_jet(1, &self.pitch.jet(t)))
            .mul::<Matrix3<f64>, Matrix3<f64>>(&axis_rotation_jet(0, &self.roll.jet(t)));
        // ω_C = (Rᵀ Ṙ)^∨, valid to the 3rd derivative from R's 4th.
        let w = r.transpose().mul::<Matrix3<f64>, Matrix3<f64>>(&r.dt());
        let wd = w.derivatives();
        let w_c = std::array::from_fn(|k| hitch_core::so3::vee(&wd[k]));
        let r0 = Rotation3::from_matrix_unchecked(r.value());
        PlatformState { p_w, q_wc: UnitQuaternion::from_rotation_matrix(&r0), w_c }
    }
    fn name(&self) -> &'static str {
        "ship_deck"
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn same_as(&self, other: &dyn PlatformMotion) -> bool {
        same_motion(self, other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Check a motion's derivatives against central differences of its own lower derivatives
    /// (position → velocity → … and attitude → ω → ω̇ …) at `t`.
    fn check_derivatives(m: &dyn PlatformMotion, t: f64) {
        let h = 1e-4;
        let (a, b, c) = (m.state(t - h), m.state(t), m.state(t + h));
        for k in 0..ORDER - 1 {
            let fd = (c.p_w[k] - a.p_w[k]) / (2.0 * h);
            let scale = 1.0 + b.p_w[k + 1].norm();
            assert!(
                (fd - b.p_w[k + 1]).norm() < 1e-6 * scale,
                "{} p order {} at t = {t}: {:e}",
                m.name(),
                k + 1,
                (fd - b.p_w[k + 1]).norm()
            );
        }
        // ω from the attitude: R(t+h) ≈ R(t−h) Exp(2h ω(t)) to O(h²).
        let w_fd = hitch_core::so3::log(&(a.q_wc.inverse() * c.q_wc)) / (2.0 * h);
        assert!((w_fd - b.w_c[0]).norm() < 1e-6, "{} ω at t = {t}: {:e}", m.name(), (w_fd - b.w_c[0]).norm());
        for k in 0..ORDER - 2 {
            let fd = (c.w_c[k] - a.w_c[k]) / (2.0 * h);
            assert!(
                (fd - b.w_c[k + 1]).norm() < 1e-6 * (1.0 + b.w_c[k + 1].norm()),
                "{} ω order {} at t = {t}",
                m.name(),
                k + 1
            );
        }
    }

    #[test]
    fn motions_are_the_same_when_of_one_type_and_equal() {
        let (a, b) = (RectanglePatrol::paper(), RectanglePatrol::paper());
        assert!(a.same_as(&b));
        let mut faster = RectanglePatrol::paper();
        faster.speed *= 1.01;
        assert!(!a.same_as(&faster));
        let deck = ShipDeck::moderate_sea();
        assert!(deck.same_as(&ShipDeck::moderate_sea()) && !deck.same_as(&a) && !a.same_as(&deck));
        assert!(!deck.same_as(&ShipDeck { speed: 2.0, ..deck }));
        assert!(AtRest::default().same_as(&AtRest::default()));
        // A motion that gives no `Any` is never the same as another (the trait's defaults).
        #[derive(Debug)]
        struct Opaque;
        impl PlatformMotion for Opaque {
            fn state(&self, _t: f64) -> PlatformState {
                PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity())
            }
            fn name(&self) -> &'static str {
                "opaque"
            }
        }
        assert!(!Opaque.same_as(&Opaque) && !AtRest::default().same_as(&Opaque));
    }

    #[test]
    fn patrol_is_smooth_and_closes_its_lap() {
        let p = RectanglePatrol::paper();
        let t_lap = p.lap_time();
        assert!((40.0..50.0).contains(&t_lap), "lap {t_lap}");
        // Every derivative is the derivative of the one below, on straights and in turns.
        for t in [1.0, 5.9, 7.0, 8.2, 13.3, 20.0, 31.7, t_lap - 0.3] {
            check_derivatives(&p, t);
        }
        // The lap closes: same state one lap later.
        let (a, b) = (p.state(3.0), p.state(3.0 + t_lap));
        assert!((a.p_w[0] - b.p_w[0]).norm() < 1e-9 && a.q_wc.angle_to(&b.q_wc) < 1e-12);
        // It stays inside the rectangle and touches each side.
        let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
        for i in 0..2000 {
            let x = p.state(i as f64 * t_lap / 2000.0).p_w[0];
            lo = lo.inf(&x);
            hi = hi.sup(&x);
        }
        assert!((lo - p.corner).norm() < 1e-3, "{lo:?}");
        assert!((hi - p.corner - Vector3::new(4.0, 2.0, 0.0)).norm() < 1e-3, "{hi:?}");
        // Entering and leaving a turn, the 4th derivative of position is continuous (C⁴).
        let t_turn = 0.5 * (4.0 - 2.0 * p.corner_cut) / p.speed;
        let (a, b) = (p.state(t_turn - 1e-9), p.state(t_turn + 1e-9));
        for k in 0..ORDER {
            assert!((a.p_w[k] - b.p_w[k]).norm() < 1e-6, "order {k}");
        }
    }

    #[test]
    fn ship_deck_derivatives_are_consistent() {
        let s = ShipDeck { speed: 1.5, heading: 0.4, ..ShipDeck::moderate_sea() };
        s.validate().unwrap();
        for t in [0.0, 1.3, 4.7, 9.9] {
            check_derivatives(&s, t);
        }
        let bad = ShipDeck { roll: Oscillation { amplitude: 0.1, period: 0.0, phase: 0.0 }, ..s };
        assert_eq!(bad.validate().unwrap_err().field, "roll.period");
    }

    #[test]
    fn the_turn_expansion_equals_the_quadrature() {
        let p = RectanglePatrol::paper();
        let nodes = gauss_legendre(24);
        let mut worst: f64 = 0.0;
        for i in 0..=200 {
            let tau = p.corner_time * i as f64 / 200.0;
            let q = turn_integral(&nodes, p.speed, p.corner_time, tau);
            let c = p.corner_integral(tau);
            worst = worst.max((c.x - q[0]).abs()).max((c.y - q[1]).abs());
        }
        // The displacement is about 1 m; one expansion of degree 40 over the whole turn was off
        // by up to 9.9e-15 at these points, the pieces of degree 16 by 8.0e-15.
        assert!(worst < 1e-14, "worst {worst:e}");
        // A quarter turn's two displacements are equal (the turn is symmetric).
        let d = p.corner_integral(p.corner_time);
        assert!((d.x - d.y).abs() < 1e-14);
    }

    #[test]
    fn the_turns_heading_is_the_smooth_step_composed_in_jets() {
        // An independent derivation of the heading's derivatives: S composed with the jet of
        // x = τ / T_c by Horner's rule in jets, then sin and cos of the jet; against the
        // derivative tables and the half-angle sine and cosine of `state`.
        let p = RectanglePatrol::paper();
        let side = p.sides[1];
        let t_turn0 = p.sides[0].t_straight + p.corner_time + side.t_straight - p.t_start;
        for i in 0..=40 {
            let tau = p.corner_time * i as f64 / 40.0;
            let x = Jet::<f64, ORDER>::from_derivatives([
                tau / p.corner_time,
                1.0 / p.corner_time,
                0.0,
                0.0,
                0.0,
            ]);
            let c = |v: f64| Jet::<f64, ORDER>::constant(v);
            let mut poly = c(70.0);
            for a in [-315.0, 540.0, -420.0, 126.0] {
                poly = x.mul::<f64, f64>(&poly) + c(a);
            }
            let x2 = x.mul::<f64, f64>(&x);
            let psi = x2.mul::<f64, f64>(&x2).mul::<f64, f64>(&x).mul::<f64, f64>(&poly).scale(FRAC_PI_2)
                + c(side.psi);
            let st = p.state(t_turn0 + tau);
            let d = psi.derivatives();
            for k in 0..ORDER - 1 {
                let w = st.w_c[k].z;
                assert!(
                    (w - d[k + 1]).abs() < 1e-13 * (1.0 + d[k + 1].abs()),
                    "tau {tau}: order {k}: {w} vs {}",
                    d[k + 1]
                );
            }
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), d[0]);
            // Horner's rule in x (here) loses two digits to cancellation late in the turn (S off
            // by up to 6.3e-14 on a grid of 1000 points, against exact rational arithmetic; 1.9e-16
            // in y = x − 1/2, as `state` sums it), and the state recovers τ from t ≈ 20 s.
            assert!((st.q_wc.coords - q.coords).norm() < 1e-13, "tau {tau}");
            let (s, co) = psi.sin_cos();
            let v = [co.derivatives(), s.derivatives()];
            for k in 1..ORDER {
                for (j, vj) in v.iter().enumerate() {
                    let e = st.p_w[k][j] - p.speed * vj[k - 1];
                    assert!(e.abs() < 1e-13 * (1.0 + vj[k - 1].abs()), "tau {tau}: p order {k}: {e}");
                }
            }
        }
    }

    #[test]
    fn the_heading_polynomials_start_and_end_the_turn_exactly() {
        let h = heading_polynomials(6.0);
        assert_eq!(horner(&h[0], -0.5), 0.0);
        assert_eq!(horner(&h[0], 0.0), 0.5 * FRAC_PI_2);
        assert_eq!(horner(&h[0], 0.5), FRAC_PI_2);
        // The first four derivatives vanish at both ends (C⁴), to round-off of their terms.
        for row in &h[1..] {
            for y in [-0.5, 0.5] {
                assert!(horner(row, y).abs() < 1e-13, "{}", horner(row, y));
            }
        }
    }

    #[test]
    fn turns_that_do_not_fit_are_refused() {
        let e = RectanglePatrol::new(Vector3::zeros(), 4.0, 0.5, 0.25, 5.0).unwrap_err();
        assert_eq!(e.field, "corner_time");
        assert_eq!(RectanglePatrol::new(Vector3::zeros(), 4.0, 2.0, 0.0, 3.0).unwrap_err().field, "speed");
    }
}
