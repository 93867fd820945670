//! Allocation of thrust and torque to rotor thrusts, with saturation that keeps thrust priority.
//!
//! The unbounded solution is the minimum-norm `f = A⁺ [T, τ]` (see [`hitch_core::rotors`]).
//! When it leaves `[f_min, f_max]`, the wrench is rebuilt in priority order, each part scaled
//! by the largest factor in `[0, 1]` that keeps every rotor within bounds:
//! 1. collective thrust `A⁺[T, 0, 0, 0]` (clamped into the feasible range),
//! 2. roll/pitch torque `A⁺[0, τx, τy, 0]`,
//! 3. yaw torque `A⁺[0, 0, 0, τz]` (the weakest axis on a multirotor, the first to give).
//!
//! Thrust is therefore never traded for attitude authority, and each torque keeps its direction.

use hitch_core::{
    Actuation, Controller, MAX_ROTORS, ParamError, RigidBodyState, RotorLayout, RotorThrusts, ThrustTorqueCmd,
};
use nalgebra::Vector4;

/// Thrust/torque → rotor thrusts with bounds; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocator {
    layout: RotorLayout,
    f_min: f64,
    f_max: f64,
}

impl Allocator {
    /// An allocator for `layout` with per-rotor thrust bounds (N).
    pub fn new(layout: RotorLayout, f_min: f64, f_max: f64) -> Result<Self, ParamError> {
        if !(f_min.is_finite() && f_min >= 0.0) {
            return Err(ParamError::new("f_min", f_min, "a finite number >= 0 (N)"));
        }
        if !(f_max.is_finite() && f_max > f_min) {
            return Err(ParamError::new("f_max", f_max, format!("a finite number > f_min ({f_min}) (N)")));
        }
        Ok(Self { layout, f_min, f_max })
    }

    /// The rotor layout.
    pub fn layout(&self) -> &RotorLayout {
        &self.layout
    }

    /// Largest `s ∈ [0, 1]` with `f_min ≤ base + s·d ≤ f_max` for every rotor.
    fn max_scale(&self, base: &[f64; MAX_ROTORS], d: &[f64; MAX_ROTORS]) -> f64 {
        let mut s: f64 = 1.0;
        for i in 0..self.layout.len() {
            if d[i] > 1e-15 {
                s = s.min((self.f_max - base[i]) / d[i]);
            } else if d[i] < -1e-15 {
                s = s.min((self.f_min - base[i]) / d[i]);
            }
        }
        s.clamp(0.0, 1.0)
    }

    /// Allocate with priorities (see the module docs).
    pub fn allocate(&self, c: &ThrustTorqueCmd) -> RotorThrusts {
        let n = self.layout.len();
        let clean = |v: f64| if v.is_finite() { v } else { 0.0 };
        // 1. Thrust: f_T is linear in T; clamp T so that every rotor is within bounds.
        let unit = self.layout.pinv_times(&Vector4::new(1.0, 0.0, 0.0, 0.0));
        let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for &u in &unit[..n] {
            if u > 1e-15 {
                t_lo = t_lo.max(self.f_min / u);
                t_hi = t_hi.min(self.f_max / u);
            }
        }
        let t = clean(c.thrust).clamp(t_lo, t_hi);
        let mut base = [0.0; MAX_ROTORS];
        for i in 0..n {
            base[i] = unit[i] * t;
        }
        // 2. Roll/pitch, 3. yaw.
        let tau = c.torque_b.map(clean);
        for w in [Vector4::new(0.0, tau.x, tau.y, 0.0), Vector4::new(0.0, 0.0, 0.0, tau.z)] {
            let d = self.layout.pinv_times(&w);
            let s = self.max_scale(&base, &d);
            for i in 0..n {
                base[i] += s * d[i];
            }
        }
        let mut out = RotorThrusts::zeros(n);
        for (o, b) in out.as_mut_slice().iter_mut().zip(base.iter()) {
            *o = b.clamp(self.f_min, self.f_max);
        }
        out
    }
}

impl Controller for Allocator {
    type Reference = ThrustTorqueCmd;
    type Aux = ();
    type Output = RotorThrusts;
    fn update(&mut self, _t: f64, _x: &RigidBodyState, _: &(), r: &ThrustTorqueCmd) -> RotorThrusts {
        self.allocate(r)
    }
}

/// The last layer of a stack whose actuation is chosen at run time (a scenario file's
/// `vehicle.actuation`): the thrust and torque as commanded, or allocated to rotor thrusts.
/// One stack type serves both, so a harness that builds stacks from files instantiates each
/// once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuate {
    /// The allocation to rotor thrusts (and the plant's motors); `None`: ideal actuation, the
    /// collective thrust and body torque applied as commanded.
    pub alloc: Option<Allocator>,
}

impl Actuate {
    /// Ideal actuation.
    pub fn ideal() -> Self {
        Self { alloc: None }
    }

    /// Through `alloc`.
    pub fn rotors(alloc: Allocator) -> Self {
        Self { alloc: Some(alloc) }
    }
}

impl Controller for Actuate {
    type Reference = ThrustTorqueCmd;
    type Aux = ();
    type Output = Actuation;
    fn update(&mut self, _t: f64, _x: &RigidBodyState, _: &(), r: &ThrustTorqueCmd) -> Actuation {
        match &self.alloc {
            None => Actuation::ThrustTorque(*r),
            Some(a) => Actuation::Rotors(a.allocate(r)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    fn alloc() -> Allocator {
        Allocator::new(RotorLayout::x_quad(0.2, 0.016).unwrap(), 0.0, 5.0).unwrap()
    }

    #[test]
    fn actuate_passes_the_wrench_or_allocates_it() {
        let c = ThrustTorqueCmd { thrust: 10.0, torque_b: Vector3::new(0.2, -0.1, 0.02) };
        let x = RigidBodyState::at_rest(Vector3::zeros());
        assert_eq!(Actuate::ideal().update(0.0, &x, &(), &c), Actuation::ThrustTorque(c));
        let a = alloc();
        assert_eq!(Actuate::rotors(a).update(0.0, &x, &(), &c), Actuation::Rotors(a.allocate(&c)));
    }

    #[test]
    fn within_bounds_round_trips_exactly() {
        let a = alloc();
        let c = ThrustTorqueCmd { thrust: 10.0, torque_b: Vector3::new(0.2, -0.1, 0.02) };
        let f = a.allocate(&c);
        let back = a.layout().wrench(f.as_slice());
        assert_relative_eq!(back.thrust, c.thrust, epsilon = 1e-12);
        assert_relative_eq!(back.torque_b, c.torque_b, epsilon = 1e-12);
    }

    #[test]
    fn saturation_keeps_thrust_then_roll_pitch_direction() {
        let a = alloc();
        // Large roll/pitch demand at moderate thrust: thrust is kept exactly, the roll/pitch
        // torque is scaled but keeps its direction, yaw gives first.
        let c = ThrustTorqueCmd { thrust: 12.0, torque_b: Vector3::new(3.0, 1.5, 0.5) };
        let f = a.allocate(&c);
        assert!(f.as_slice().iter().all(|&fi| (0.0..=5.0).contains(&fi)));
        let back = a.layout().wrench(f.as_slice());
        assert_relative_eq!(back.thrust, 12.0, epsilon = 1e-12);
        let rp = Vector3::new(back.torque_b.x, back.torque_b.y, 0.0);
        assert_relative_eq!(rp.normalize(), Vector3::new(3.0, 1.5, 0.0).normalize(), epsilon = 1e-12);
        assert_relative_eq!(back.torque_b.z, 0.0, epsilon = 1e-12);
        // Too much thrust: clamp to the most the rotors give, no torque lost at zero torque.
        let f = a.allocate(&ThrustTorqueCmd { thrust: 100.0, torque_b: Vector3::zeros() });
        assert_relative_eq!(a.layout().wrench(f.as_slice()).thrust, 20.0, epsilon = 1e-12);
        // NaN input does not propagate.
        let f = a.allocate(&ThrustTorqueCmd { thrust: f64::NAN, torque_b: Vector3::new(f64::NAN, 0.0, 0.0) });
        assert!(f.as_slice().iter().all(|v| v.is_finite()));
    }
}
