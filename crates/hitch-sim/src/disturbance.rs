//! Disturbances: steady wind, Dryden gusts, and external force profiles.
//!
//! They produce the [`Environment`] a plant sees during each physics step. Gusts are random
//! processes driven only by the RNG the harness hands in.

use hitch_core::error::{check_finite, check_non_negative, check_positive, check_vec3};
use hitch_core::{Environment, GRAVITY, ParamError, RigidBodyState, Wrench};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797 forms), frozen-field with airspeed `V`.
///
/// Longitudinal: `H_u(s) = σ_u √(2L_u/πV) / (1 + (L_u/V) s)`.
/// Lateral and vertical: `H(s) = σ √(L/πV) (1 + √3 (L/V) s) / (1 + (L/V) s)²`.
/// Each filter is driven by white noise of unit one-sided spectral density, so the stationary
/// standard deviation of each component is `σ` (checked in the tests). Components are along
/// the mean wind (u), horizontal across it (v) and vertical (w).
#[derive(Debug, Clone, PartialEq)]
pub struct DrydenGust {
    /// Turbulence intensities `[σ_u, σ_v, σ_w]` (m/s).
    pub sigma: Vector3<f64>,
    /// Scale lengths `[L_u, L_v, L_w]` (m).
    pub length: Vector3<f64>,
    /// Airspeed used in the frozen-turbulence time scale (m/s), > 0.
    pub airspeed: f64,
    // Filter states: u (1), v (2), w (2).
    xu: f64,
    xv: [f64; 2],
    xw: [f64; 2],
}

impl DrydenGust {
    /// A gust model; validated.
    pub fn new(sigma: Vector3<f64>, length: Vector3<f64>, airspeed: f64) -> Result<Self, ParamError> {
        check_vec3("sigma", &sigma, false)?;
        if sigma.iter().any(|s| *s < 0.0) {
            return Err(ParamError::new("sigma", format!("{sigma:?}"), "non-negative (m/s)"));
        }
        check_vec3("length", &length, true)?;
        check_positive("airspeed", airspeed)?;
        Ok(Self { sigma, length, airspeed, xu: 0.0, xv: [0.0; 2], xw: [0.0; 2] })
    }

    /// Low-altitude intensities and scales at height `h` (m) for a 6 m/s wind at 20 ft
    /// (MIL-HDBK-1797 "light" turbulence): `σ_w = 0.1 W₂₀`, `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`,
    /// `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2` (h in feet in the handbook; here
    /// converted from metres).
    pub fn low_altitude(height_m: f64, wind20_mps: f64, airspeed: f64) -> Result<Self, ParamError> {
        check_positive("height", height_m)?;
        check_non_negative("wind20", wind20_mps)?;
        let h_ft = (height_m / 0.3048).max(10.0);
        let k = 0.177 + 0.000823 * h_ft;
        let sw = 0.1 * wind20_mps;
        let su = sw / k.powf(0.4);
        let lw = h_ft * 0.3048;
        let lu = h_ft / k.powf(1.2) * 0.3048;
        Self::new(Vector3::new(su, su, sw), Vector3::new(lu, lu, lw), airspeed)
    }

    /// Advance by `dt` and return the gust `[u, v, w]` (m/s).
    pub fn step<R: Rng + ?Sized>(&mut self, dt: f64, rng: &mut R) -> Vector3<f64> {
        // Unit one-sided PSD (rad/s) = two-sided intensity π: discrete std √(π/dt).
        let q = (std::f64::consts::PI / dt).sqrt();
        let mut eta = || -> f64 { StandardNormal.sample(rng) };
        let v = self.airspeed;
        // Longitudinal, first order.
        let tau = self.length.x / v;
        let ku = self.sigma.x * (2.0 * self.length.x / (std::f64::consts::PI * v)).sqrt();
        let n = eta() * q;
        let a = (-dt / tau).exp();
        // Exact discretisation of τ ẋ = −x + K n for n held over the step.
        self.xu = a * self.xu + (1.0 - a) * ku * n;
        let second = |x: &mut [f64; 2], sigma: f64, l: f64, n: f64| -> f64 {
            let tau = l / v;
            let k = sigma * (l / (std::f64::consts::PI * v)).sqrt();
            // τ² z̈ + 2τ ż + z = n,  y = K (z + √3 τ ż); semi-implicit Euler (dt ≪ τ).
            let zdd = (n - 2.0 * tau * x[1] - x[0]) / (tau * tau);
            x[1] += zdd * dt;
            x[0] += x[1] * dt;
            k * (x[0] + 3f64.sqrt() * tau * x[1])
        };
        let (nv, nw) = (eta() * q, eta() * q);
        let gv = second(&mut self.xv, self.sigma.y, self.length.y, nv);
        let gw = second(&mut self.xw, self.sigma.z, self.length.z, nw);
        Vector3::new(self.xu, gv, gw)
    }
}

/// An external force acting on the vehicle's centre of mass (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceProfile {
    /// Always on.
    Constant {
        /// Force (N).
        force: Vector3<f64>,
    },
    /// Off before `t0`, on after.
    Step {
        /// Onset (s).
        t0: f64,
        /// Force (N).
        force: Vector3<f64>,
    },
    /// On during `[t0, t0 + duration)`.
    Pulse {
        /// Onset (s).
        t0: f64,
        /// Duration (s).
        duration: f64,
        /// Force (N).
        force: Vector3<f64>,
    },
    /// `amplitude · sin(2π f t + phase)`.
    Sine {
        /// Amplitude (N).
        amplitude: Vector3<f64>,
        /// Frequency (Hz).
        frequency: f64,
        /// Phase (rad).
        phase: f64,
    },
}

impl ForceProfile {
    /// Force at time `t` (N).
    pub fn force(&self, t: f64) -> Vector3<f64> {
        match *self {
            Self::Constant { force } => force,
            Self::Step { t0, force } => {
                if t >= t0 {
                    force
                } else {
                    Vector3::zeros()
                }
            }
            Self::Pulse { t0, duration, force } => {
                if t >= t0 && t < t0 + duration {
                    force
                } else {
                    Vector3::zeros()
                }
            }
            Self::Sine { amplitude, frequency, phase } => {
                amplitude * (std::f64::consts::TAU * frequency * t + phase).sin()
            }
        }
    }

    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            Self::Constant { force } => check_vec3("force", force, false),
            Self::Step { t0, force } => {
                check_non_negative("t0", *t0)?;
                check_vec3("force", force, false)
            }
            Self::Pulse { t0, duration, force } => {
                check_non_negative("t0", *t0)?;
                check_positive("duration", *duration)?;
                check_vec3("force", force, false)
            }
            Self::Sine { amplitude, frequency, phase } => {
                check_vec3("amplitude", amplitude, false)?;
                check_non_negative("frequency", *frequency)?;
                check_finite("phase", *phase).map(|_| ())
            }
        }
    }
}

/// All disturbances of a run.
#[derive(Debug, Clone, Default)]
pub struct Disturbances {
    /// Steady wind, world frame (m/s).
    pub wind_w: Vector3<f64>,
    /// Gusts on top of the steady wind.
    pub gust: Option<DrydenGust>,
    /// External forces, summed.
    pub forces: Vec<ForceProfile>,
    /// Gravity (m/s²).
    pub gravity: Option<f64>,
}

impl Disturbances {
    /// The environment at time `t`; advances the gust filters by `dt`.
    pub fn environment<R: Rng + ?Sized>(
        &mut self,
        t: f64,
        dt: f64,
        _x: &RigidBodyState,
        rng: &mut R,
    ) -> Environment {
        let mut wind = self.wind_w;
        if let Some(g) = self.gust.as_mut() {
            let uvw = g.step(dt, rng);
            // Axes: u along the horizontal mean wind (east if calm), v across it, w up.
            let h = Vector3::new(self.wind_w.x, self.wind_w.y, 0.0);
            let ex = if h.norm() > 1e-9 { h.normalize() } else { Vector3::x() };
            let ey = Vector3::z().cross(&ex);
            wind += Matrix3::from_columns(&[ex, ey, Vector3::z()]) * uvw;
        }
        let force = self.forces.iter().fold(Vector3::zeros(), |acc, f| acc + f.force(t));
        Environment { gravity: self.gravity.unwrap_or(GRAVITY), wind_w: wind, ext: Wrench::force(force) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn dryden_standard_deviations_match_sigma() {
        // Short scale lengths so that 2000 s hold many correlation times.
        let mut g =
            DrydenGust::new(Vector3::new(1.0, 0.8, 0.5), Vector3::new(20.0, 20.0, 10.0), 10.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let dt = 0.01;
        let n = 200_000;
        let mut s2 = Vector3::zeros();
        for _ in 0..2000 {
            g.step(dt, &mut rng); // burn-in
        }
        for _ in 0..n {
            let v = g.step(dt, &mut rng);
            s2 += v.component_mul(&v);
        }
        let sd = (s2 / n as f64).map(f64::sqrt);
        // ~1000 correlation times: a ~5 % standard error on σ; 15 % tolerance.
        for (got, want) in sd.iter().zip([1.0, 0.8, 0.5]) {
            assert!((got / want - 1.0).abs() < 0.15, "σ {got} vs {want}");
        }
    }

    #[test]
    fn same_seed_same_gusts() {
        let run = |seed| {
            let mut g = DrydenGust::low_altitude(10.0, 6.0, 5.0).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..100).map(|_| g.step(0.01, &mut rng)).collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn force_profiles() {
        let f = Vector3::new(1.0, 0.0, 0.0);
        assert_eq!(ForceProfile::Step { t0: 1.0, force: f }.force(0.5), Vector3::zeros());
        assert_eq!(ForceProfile::Pulse { t0: 1.0, duration: 0.5, force: f }.force(1.2), f);
        assert_eq!(ForceProfile::Pulse { t0: 1.0, duration: 0.5, force: f }.force(1.6), Vector3::zeros());
        assert!(ForceProfile::Pulse { t0: 1.0, duration: -1.0, force: f }.validate().is_err());
    }
}
