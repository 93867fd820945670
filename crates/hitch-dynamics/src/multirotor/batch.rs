//! Four multirotors flown side by side in vector lanes ([`BatchPlant`]): their parameters
//! gathered once ([`MultirotorBatch`]), their vector field ([`super::field`], evaluated over
//! [`Lanes`]) and their whole RK4 step in lanes. A step gathers the four states once, keeps
//! every stage in lanes (the retractions and `dexp⁻¹` through the SO(3) series of
//! `hitch_core::so3`; a lane whose rotation is too large for them takes the closed form alone)
//! and scatters them once. Lane `l` is bit for bit vehicle `l` alone (the tests below).

use super::field::{FieldInputs, FieldParams, FieldShape, FieldState, accelerations, loads, tangent};
use super::{Multirotor, MultirotorState, MultirotorTangent};
use hitch_core::lanes::{self, BatchPlant, LANES, LaneState, LaneTangent, Lanes, V3};
use hitch_core::{Actuation, Environment, RigidBodyState, so3};
use nalgebra::{Quaternion, UnitQuaternion};

/// [`LANES`] multirotors' field parameters side by side, and the shape they share.
#[derive(Debug, Clone)]
pub struct MultirotorBatch {
    p: FieldParams<Lanes>,
    shape: FieldShape,
}

impl MultirotorBatch {
    /// The lanes' vector field for `N` commanded rotors.
    #[inline(always)]
    fn field<const N: usize>(
        &self,
        xs: &[MultirotorState; LANES],
        cmds: [&[f64]; LANES],
        envs: [&Environment; LANES],
    ) -> [MultirotorTangent; LANES] {
        let speeds: [Lanes; N] = lanes::gather(|l| std::array::from_fn(|i| xs[l].rotor_speeds[i]));
        let cmd: [Lanes; N] = lanes::gather(|l| std::array::from_fn(|i| cmds[l][i]));
        let v_w = lanes::gather(|l| xs[l].body.v_w.into());
        let w_b = lanes::gather(|l| xs[l].body.w_b.into());
        let x = FieldState {
            q: lanes::gather(|l| xs[l].body.q_wb.coords.into()),
            v_w,
            w_b,
            rotor_speeds: &speeds,
        };
        let u = FieldInputs {
            cmd: &cmd,
            wind_w: lanes::gather(|l| envs[l].wind_w.into()),
            f_ext: lanes::gather(|l| envs[l].ext.force.into()),
            tau_ext: lanes::gather(|l| envs[l].ext.torque.into()),
        };
        let (f_w, tau, rates) = loads(&self.p, self.shape, &x, &u);
        let g = Lanes::new(std::array::from_fn(|l| envs[l].gravity));
        let (a_w, dw) = accelerations(&self.p, &f_w, &tau, &x.w_b, g);
        let (rates, a_w, dw) = (lanes::scatter(&rates), lanes::scatter(&a_w), lanes::scatter(&dw));
        std::array::from_fn(|l| tangent(&xs[l], &a_w[l], &dw[l], &rates[l]))
    }
}

/// A batch's state in lanes: position, velocity, attitude `[i, j, k, w]`, body rates, the `N`
/// rotor speeds.
#[derive(Clone, Copy)]
struct StateLanes<const N: usize> {
    p: V3<Lanes>,
    v: V3<Lanes>,
    q: [Lanes; 4],
    w: V3<Lanes>,
    r: [Lanes; N],
}

/// A batch's tangent in lanes: the blocks of [`MultirotorTangent`].
#[derive(Clone, Copy)]
struct TangentLanes<const N: usize> {
    dp: V3<Lanes>,
    dv: V3<Lanes>,
    dth: V3<Lanes>,
    dw: V3<Lanes>,
    dr: [Lanes; N],
}

impl<const N: usize> LaneTangent for TangentLanes<N> {
    #[inline(always)]
    fn scaled(&self, k: Lanes) -> Self {
        use lanes::scale;
        Self {
            dp: scale(&self.dp, k),
            dv: scale(&self.dv, k),
            dth: scale(&self.dth, k),
            dw: scale(&self.dw, k),
            dr: scale(&self.dr, k),
        }
    }

    #[inline(always)]
    fn axpy(&self, k: Lanes, o: &Self) -> Self {
        use lanes::axpy;
        Self {
            dp: axpy(&self.dp, k, &o.dp),
            dv: axpy(&self.dv, k, &o.dv),
            dth: axpy(&self.dth, k, &o.dth),
            dw: axpy(&self.dw, k, &o.dw),
            dr: axpy(&self.dr, k, &o.dr),
        }
    }

    /// `dexp⁻¹`: the attitude block of `v` (found at `x ⊕ self`) mapped back by `J_r⁻¹(δθ)`, as
    /// `MultirotorState::dexp_inv`.
    #[inline(always)]
    fn dexp_inv(&self, mut v: Self) -> Self {
        v.dth = so3::right_jacobian_inv_mul_lanes(&self.dth, &v.dth);
        v
    }
}

impl<const N: usize> StateLanes<N> {
    #[inline(always)]
    fn of(xs: &[MultirotorState; LANES]) -> Self {
        Self {
            p: lanes::gather(|l| xs[l].body.p_w.into()),
            v: lanes::gather(|l| xs[l].body.v_w.into()),
            q: lanes::gather(|l| xs[l].body.q_wb.coords.into()),
            w: lanes::gather(|l| xs[l].body.w_b.into()),
            r: lanes::gather(|l| std::array::from_fn(|i| xs[l].rotor_speeds[i])),
        }
    }
}

impl<const N: usize> LaneState for StateLanes<N> {
    type Tangent = TangentLanes<N>;
    /// `x ⊕ δ`, as `MultirotorState::retract`.
    #[inline(always)]
    fn retract(&self, d: &TangentLanes<N>) -> Self {
        Self {
            p: lanes::add(&self.p, &d.dp),
            v: lanes::add(&self.v, &d.dv),
            q: so3::compose_lanes(&self.q, &d.dth),
            w: lanes::add(&self.w, &d.dw),
            r: lanes::add(&self.r, &d.dr),
        }
    }
}

impl MultirotorBatch {
    /// The lanes' vector field on a state in lanes.
    #[inline(always)]
    fn field_lanes<const N: usize>(
        &self,
        x: &StateLanes<N>,
        u: &FieldInputs<'_, Lanes, N>,
        g: Lanes,
    ) -> TangentLanes<N> {
        let fx = FieldState { q: x.q, v_w: x.v, w_b: x.w, rotor_speeds: &x.r };
        let (f_w, tau, dr) = loads(&self.p, self.shape, &fx, u);
        let (dv, dw) = accelerations(&self.p, &f_w, &tau, &x.w, g);
        TangentLanes { dp: x.v, dv, dth: x.w, dw, dr }
    }

    /// `rk4_step` of the lanes, every stage in lanes: the same operations as
    /// [`hitch_core::integrate::rk4_step`] on `MultirotorState`, lane by lane.
    #[inline(always)]
    fn rk4<const N: usize>(
        &self,
        xs: &[MultirotorState; LANES],
        h: f64,
        cmds: [&[f64]; LANES],
        envs: [&Environment; LANES],
    ) -> [MultirotorState; LANES] {
        let cmd: [Lanes; N] = lanes::gather(|l| std::array::from_fn(|i| cmds[l][i]));
        let u = FieldInputs {
            cmd: &cmd,
            wind_w: lanes::gather(|l| envs[l].wind_w.into()),
            f_ext: lanes::gather(|l| envs[l].ext.force.into()),
            tau_ext: lanes::gather(|l| envs[l].ext.torque.into()),
        };
        let g = Lanes::new(std::array::from_fn(|l| envs[l].gravity));
        let x1 = lanes::rk4_in_lanes(&StateLanes::<N>::of(xs), h, |s| self.field_lanes(s, &u, g));
        let (p, v, q, w, r) = (
            lanes::scatter(&x1.p),
            lanes::scatter(&x1.v),
            lanes::scatter(&x1.q),
            lanes::scatter(&x1.w),
            lanes::scatter(&x1.r),
        );
        std::array::from_fn(|l| {
            let mut rotor_speeds = xs[l].rotor_speeds;
            rotor_speeds[..N].copy_from_slice(&r[l]);
            MultirotorState {
                body: RigidBodyState {
                    p_w: p[l].into(),
                    v_w: v[l].into(),
                    q_wb: UnitQuaternion::new_unchecked(Quaternion::new(q[l][3], q[l][0], q[l][1], q[l][2])),
                    w_b: w[l].into(),
                },
                rotor_speeds,
            }
        })
    }

    /// Euler's equation `J ẇ = τ − w × J w` of the lanes' vehicles, solved for `ẇ`
    /// ([`Multirotor::angular_acceleration`] lane by lane, bit for bit).
    #[inline(always)]
    pub(crate) fn angular_acceleration(&self, w_b: &V3<Lanes>, tau: &V3<Lanes>) -> V3<Lanes> {
        super::field::angular_acceleration(&self.p, w_b, tau)
    }

    /// Whether the vehicles have body drag (with ideal actuation, the only term of their loads
    /// besides the commanded thrust and torque and the external wrench).
    pub(crate) fn body_drag(&self) -> bool {
        self.shape.body_drag
    }

    /// The rotor commands of every lane when all are for the batch's `n` rotors.
    fn commands<'a>(&self, us: [&'a Actuation; LANES]) -> Option<[&'a [f64]; LANES]> {
        let mut cmds: [&[f64]; LANES] = [&[]; LANES];
        for (c, u) in cmds.iter_mut().zip(us) {
            match u {
                Actuation::Rotors(r) if r.len() == self.shape.rotors => *c = r.as_slice(),
                _ => return None,
            }
        }
        Some(cmds)
    }
}

/// An array of 3-vectors of the four lanes' parameters, in lanes (the inertias' rows, the rotors'
/// positions and torques).
fn rows<const M: usize>(
    f: &[&FieldParams<f64>; LANES],
    g: fn(&FieldParams<f64>) -> [V3<f64>; M],
) -> [V3<Lanes>; M] {
    std::array::from_fn(|i| lanes::gather(|l| g(f[l])[i]))
}

impl BatchPlant for Multirotor {
    type Batch = MultirotorBatch;

    fn batch(plants: [&Self; LANES]) -> Option<MultirotorBatch> {
        let shape = plants[0].shape;
        if plants.iter().any(|p| p.shape != shape) {
            return None;
        }
        let f: [&FieldParams<f64>; LANES] = plants.map(|p| &p.field);
        let s = |g: fn(&FieldParams<f64>) -> f64| Lanes::new(std::array::from_fn(|l| g(f[l])));
        let v = |g: fn(&FieldParams<f64>) -> V3<f64>| lanes::gather(|l| g(f[l]));
        let p = FieldParams {
            inv_mass: s(|p| p.inv_mass),
            k_thrust: s(|p| p.k_thrust),
            inv_k_thrust: s(|p| p.inv_k_thrust),
            rotor_speed_min: s(|p| p.rotor_speed_min),
            rotor_speed_max: s(|p| p.rotor_speed_max),
            inv_motor_tau: s(|p| p.inv_motor_tau),
            rotor_drag: v(|p| p.rotor_drag),
            drag_linear: v(|p| p.drag_linear),
            drag_quadratic: v(|p| p.drag_quadratic),
            inertia: rows(&f, |p| p.inertia),
            inertia_inv: rows(&f, |p| p.inertia_inv),
            r: rows(&f, |p| p.r),
            torque: rows(&f, |p| p.torque),
        };
        Some(MultirotorBatch { p, shape })
    }

    fn derivative_lanes(
        batch: &MultirotorBatch,
        _plants: [&Self; LANES],
        _t: f64,
        xs: &[MultirotorState; LANES],
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[MultirotorTangent; LANES]> {
        let cmds = batch.commands(us)?;
        match batch.shape.rotors {
            4 => Some(batch.field::<4>(xs, cmds, envs)),
            6 => Some(batch.field::<6>(xs, cmds, envs)),
            8 => Some(batch.field::<8>(xs, cmds, envs)),
            _ => None,
        }
    }

    fn rk4_step_lanes(
        batch: &MultirotorBatch,
        _plants: [&Self; LANES],
        _t: f64,
        xs: &[MultirotorState; LANES],
        h: f64,
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[MultirotorState; LANES]> {
        let cmds = batch.commands(us)?;
        match batch.shape.rotors {
            4 => Some(batch.rk4::<4>(xs, h, cmds, envs)),
            6 => Some(batch.rk4::<6>(xs, h, cmds, envs)),
            8 => Some(batch.rk4::<8>(xs, h, cmds, envs)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params;
    use hitch_core::{Plant, RotorThrusts, ThrustTorqueCmd, Wrench};
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    use crate::test_draw::Draw;

    /// Four vehicles of one shape with their own parameters, states, commands and environments.
    fn lanes_of(
        d: &mut Draw,
        n: usize,
        lag: f64,
        drag: bool,
    ) -> ([Multirotor; LANES], [MultirotorState; LANES], [Actuation; LANES], [Environment; LANES]) {
        let quads = std::array::from_fn(|_| {
            let mut p = params::crazyflie();
            p.rotors = n;
            p.motor_tau = lag * (1.0 + 0.2 * d.next());
            p.mass *= 1.0 + 0.1 * d.next();
            p.k_thrust *= 1.0 + 0.05 * d.next();
            let j = Vector3::new(1.4e-5, 1.4e-5, 2.2e-5).component_mul(&(Vector3::repeat(1.0) + d.v3(0.1)));
            p.inertia =
                Matrix3::from_diagonal(&j) + Matrix3::new(0.0, 1e-7, 0.0, 1e-7, 0.0, -2e-7, 0.0, -2e-7, 0.0);
            if drag {
                p.drag_linear = Vector3::new(0.01, 0.02, 0.03) * (1.0 + 0.3 * d.next());
                p.drag_quadratic = Vector3::new(0.001, 0.002, 0.004);
                p.rotor_drag = Vector3::new(9e-7, 1.1e-6, 7e-7) * (1.0 + 0.3 * d.next());
            } else {
                p.drag_linear = Vector3::zeros();
                p.drag_quadratic = Vector3::zeros();
                p.rotor_drag = Vector3::zeros();
            }
            Multirotor::new(p).unwrap()
        });
        let xs = std::array::from_fn(|l: usize| {
            let q: &Multirotor = &quads[l];
            let mut x = q.hover_state(d.v3(3.0));
            x.body.v_w = d.v3(4.0);
            x.body.w_b = d.v3(5.0);
            x.body.q_wb = UnitQuaternion::from_euler_angles(d.next() * 3.0, d.next() * 1.5, d.next() * 3.0);
            for w in &mut x.rotor_speeds[..n] {
                *w = 1500.0 + 1000.0 * d.next();
            }
            x
        });
        let us = std::array::from_fn(|_| {
            // Commands in and beyond the rotors' range, including non-positive ones.
            let f: Vec<f64> = (0..n).map(|_| 0.2 * d.next() + 0.05).collect();
            Actuation::Rotors(RotorThrusts::from_slice(&f).unwrap())
        });
        let envs = std::array::from_fn(|_| Environment {
            gravity: 9.80665 + 0.01 * d.next(),
            wind_w: d.v3(3.0),
            ext: Wrench { force: d.v3(0.1), torque: d.v3(1e-3) },
        });
        (quads, xs, us, envs)
    }

    #[test]
    fn each_lane_of_a_batch_is_its_vehicle_alone_bit_for_bit() {
        let mut d = Draw(0x9e37_79b9_7f4a_7c15);
        for (n, lag, drag) in
            [(4, 0.05, true), (4, 0.0, true), (6, 0.02, false), (8, 0.03, true), (4, 0.0, false)]
        {
            for _ in 0..50 {
                let (quads, xs, us, envs) = lanes_of(&mut d, n, lag, drag);
                let batch = Multirotor::batch(std::array::from_fn(|l| &quads[l])).expect("one shape");
                let t = d.next();
                let got = Multirotor::derivative_lanes(
                    &batch,
                    std::array::from_fn(|l| &quads[l]),
                    t,
                    &xs,
                    std::array::from_fn(|l| &us[l]),
                    std::array::from_fn(|l| &envs[l]),
                )
                .expect("rotor commands");
                for l in 0..LANES {
                    let want = quads[l].derivative(t, &xs[l], &us[l], &envs[l]);
                    let (g, w): (Vec<u64>, Vec<u64>) =
                        got[l].iter().zip(want.iter()).map(|(a, b)| (a.to_bits(), b.to_bits())).unzip();
                    assert_eq!(g, w, "{n} rotors, lag {lag}, drag {drag}, lane {l}");
                }
            }
        }
    }

    #[test]
    fn a_batched_rk4_step_is_each_vehicles_step_alone_bit_for_bit() {
        use hitch_core::integrate::rk4_step;
        let mut d = Draw(0x5eed);
        // Steps small and large enough for the SO(3) maps' series and closed forms (the body
        // rates reach 5 rad/s: 0.02 rad per step above h = 4 ms).
        for (n, lag, drag, h) in
            [(4, 0.05, true, 1e-3), (4, 0.0, false, 5e-3), (6, 0.02, true, 2e-3), (8, 0.03, true, 8e-3)]
        {
            for _ in 0..50 {
                let (quads, xs, us, envs) = lanes_of(&mut d, n, lag, drag);
                let batch = Multirotor::batch(std::array::from_fn(|l| &quads[l])).unwrap();
                let got = Multirotor::rk4_step_lanes(
                    &batch,
                    std::array::from_fn(|l| &quads[l]),
                    0.0,
                    &xs,
                    h,
                    std::array::from_fn(|l| &us[l]),
                    std::array::from_fn(|l| &envs[l]),
                )
                .unwrap();
                for l in 0..LANES {
                    let want = rk4_step(0.0, &xs[l], h, |t, x| quads[l].derivative(t, x, &us[l], &envs[l]));
                    assert_eq!(got[l], want, "{n} rotors, lag {lag}, drag {drag}, h {h}, lane {l}");
                }
            }
        }
    }

    #[test]
    fn a_batch_takes_one_shape_and_rotor_commands_only() {
        let mut d = Draw(7);
        let (mut quads, xs, mut us, envs) = lanes_of(&mut d, 4, 0.05, true);
        let refs = |q: &[Multirotor; LANES]| -> Option<MultirotorBatch> {
            Multirotor::batch(std::array::from_fn(|l| &q[l]))
        };
        let batch = refs(&quads).unwrap();
        // A command of another length, or ideal actuation, is not the batch's.
        us[2] = Actuation::Rotors(RotorThrusts::from_slice(&[0.1, 0.1, 0.1]).unwrap());
        let field = |us: &[Actuation; LANES]| {
            Multirotor::derivative_lanes(
                &batch,
                std::array::from_fn(|l| &quads[l]),
                0.0,
                &xs,
                std::array::from_fn(|l| &us[l]),
                std::array::from_fn(|l| &envs[l]),
            )
        };
        assert!(field(&us).is_none());
        us[2] = Actuation::ThrustTorque(ThrustTorqueCmd::default());
        assert!(field(&us).is_none());
        // A vehicle without motor lag, or without drag, or with six rotors, has another field.
        for change in [
            (|p: &mut crate::MultirotorParams| p.motor_tau = 0.0) as fn(&mut crate::MultirotorParams),
            |p| p.rotor_drag = Vector3::zeros(),
            |p| {
                p.drag_linear = Vector3::zeros();
                p.drag_quadratic = Vector3::zeros()
            },
            |p| p.rotors = 6,
        ] {
            let mut p = quads[1].params().clone();
            change(&mut p);
            let saved = std::mem::replace(&mut quads[1], Multirotor::new(p).unwrap());
            assert!(refs(&quads).is_none());
            quads[1] = saved;
        }
        assert!(refs(&quads).is_some());
    }
}
