//! The state of a [`Cooperative`](super::Cooperative) system and its tangent: the payload on
//! SO(3), each taut cable on S², each slack vehicle free; moved only by `retract`.

use hitch_core::command::MAX_ROTORS;
use hitch_core::manifold::{Manifold, TangentVector};
use hitch_core::{S2, so3};
use nalgebra::{SVector, UnitQuaternion, Vector3};

/// One vehicle of a [`CooperativeState`] and its cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableVehicle {
    /// Cable direction, vehicle to attachment point (taut; while slack, the last taut one).
    pub xi: S2,
    /// Its angular velocity (rad/s, world, ⊥ `xi`; zero while slack).
    pub w: Vector3<f64>,
    /// Vehicle position while slack (m, world; stale while taut).
    pub x: Vector3<f64>,
    /// Vehicle velocity while slack (m/s, world; stale while taut).
    pub v: Vector3<f64>,
    /// Vehicle attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Vehicle body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Rotor speeds (rad/s).
    pub rotor_speeds: [f64; MAX_ROTORS],
    /// Whether the cable is taut.
    pub taut: bool,
}

/// State of a [`Cooperative`](super::Cooperative) system.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeState {
    /// Payload position (m, world).
    pub x_l: Vector3<f64>,
    /// Payload velocity (m/s, world).
    pub v_l: Vector3<f64>,
    /// Payload attitude, payload to world.
    pub q_l: UnitQuaternion<f64>,
    /// Payload body rate (rad/s, payload frame).
    pub w_l: Vector3<f64>,
    /// The vehicles, one per cable.
    pub vehicles: Vec<CableVehicle>,
}

/// Size of one vehicle's tangent: cable (6), free vehicle (6), attitude and rate (6), rotors.
pub const VEHICLE_TANGENT: usize = 18 + MAX_ROTORS;

pub(super) const I_XI: usize = 0;
pub(super) const I_W: usize = 3;
pub(super) const I_X: usize = 6;
pub(super) const I_V: usize = 9;
pub(super) const I_TH: usize = 12;
pub(super) const I_WB: usize = 15;
pub(super) const I_ROT: usize = 18;

/// Tangent of [`CooperativeState`]: the payload's `[ẋ_L, v̇_L, Ω, Ω̇]` and per vehicle
/// `[ω (ξ's rate), ω̇, ẋ, v̇, ω_b, ω̇_b, rotor-speed rates]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeTangent {
    /// The payload's part.
    pub payload: SVector<f64, 12>,
    /// Each vehicle's part.
    pub vehicles: Vec<SVector<f64, VEHICLE_TANGENT>>,
}

impl CooperativeTangent {
    /// Zero for `n` vehicles.
    pub fn zeros(n: usize) -> Self {
        Self { payload: SVector::zeros(), vehicles: vec![SVector::zeros(); n] }
    }
}

impl TangentVector for CooperativeTangent {
    #[inline]
    fn axpy(&mut self, a: f64, other: &Self) {
        self.payload += other.payload * a;
        for (s, o) in self.vehicles.iter_mut().zip(&other.vehicles) {
            *s += o * a;
        }
    }
    #[inline]
    fn scaled(&self, a: f64) -> Self {
        Self { payload: self.payload * a, vehicles: self.vehicles.iter().map(|v| v * a).collect() }
    }
    fn is_finite(&self) -> bool {
        self.payload.iter().all(|v| v.is_finite())
            && self.vehicles.iter().all(|v| v.iter().all(|c| c.is_finite()))
    }
}

fn v3<const N: usize>(d: &SVector<f64, N>, i: usize) -> Vector3<f64> {
    Vector3::new(d[i], d[i + 1], d[i + 2])
}

impl Manifold for CooperativeState {
    type Tangent = CooperativeTangent;

    fn retract(&self, d: &CooperativeTangent) -> Self {
        let p = &d.payload;
        let vehicles = self
            .vehicles
            .iter()
            .zip(&d.vehicles)
            .map(|(s, d)| {
                let mut rotor_speeds = s.rotor_speeds;
                for (i, w) in rotor_speeds.iter_mut().enumerate() {
                    *w += d[I_ROT + i];
                }
                CableVehicle {
                    xi: s.xi.retract(&v3(d, I_XI)),
                    w: s.w + v3(d, I_W),
                    x: s.x + v3(d, I_X),
                    v: s.v + v3(d, I_V),
                    q_wb: so3::compose(&s.q_wb, &v3(d, I_TH)),
                    w_b: s.w_b + v3(d, I_WB),
                    rotor_speeds,
                    taut: s.taut,
                }
            })
            .collect();
        Self {
            x_l: self.x_l + v3(p, 0),
            v_l: self.v_l + v3(p, 3),
            q_l: so3::compose(&self.q_l, &v3(p, 6)),
            w_l: self.w_l + v3(p, 9),
            vehicles,
        }
    }

    fn dexp_inv(&self, delta: &CooperativeTangent, v: &CooperativeTangent) -> CooperativeTangent {
        let mut out = v.clone();
        out.payload
            .fixed_rows_mut::<3>(6)
            .copy_from(&so3::right_jacobian_inv_mul(&v3(&delta.payload, 6), &v3(&v.payload, 6)));
        for ((o, s), (dl, vv)) in
            out.vehicles.iter_mut().zip(&self.vehicles).zip(delta.vehicles.iter().zip(&v.vehicles))
        {
            o.fixed_rows_mut::<3>(I_XI).copy_from(&s.xi.dexp_inv(&v3(dl, I_XI), &v3(vv, I_XI)));
            o.fixed_rows_mut::<3>(I_TH).copy_from(&so3::right_jacobian_inv_mul(&v3(dl, I_TH), &v3(vv, I_TH)));
        }
        out
    }

    fn is_finite(&self) -> bool {
        [self.x_l, self.v_l, self.w_l].iter().all(|v| v.iter().all(|c| c.is_finite()))
            && self.q_l.coords.iter().all(|c| c.is_finite())
            && self.vehicles.iter().all(|s| {
                [s.w, s.x, s.v, s.w_b].iter().all(|v| v.iter().all(|c| c.is_finite()))
                    && s.xi.is_finite()
                    && s.q_wb.coords.iter().all(|c| c.is_finite())
                    && s.rotor_speeds.iter().all(|c| c.is_finite())
            })
    }
}
