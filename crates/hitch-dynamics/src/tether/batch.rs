//! Four tethered vehicles side by side in vector lanes ([`BatchPlant`]): the link's Lagrangian
//! field of the module docs and the whole RK4 step in lanes, as the multirotor's batch does
//! (`crate::multirotor::MultirotorBatch`). A step gathers the four states once and keeps every
//! stage in lanes; per lane stays only the platform's state at the stage's time (each plant's
//! own motion, through its cache). The sines and cosines of `φ` and `δ` are
//! [`Real::sin_cos`]'s, for one plant alone as for lanes. Every operation is the scalar
//! field's, in nalgebra's order, so lane `l` is bit for bit plant `l` alone (the tests below).
//!
//! The batch takes ideal thrust-and-torque commands (with or without the plants' first-order
//! lag) on vehicles without body drag: the tether cases' actuation. Rotor commands, and drag,
//! fly one plant at a time.

use super::{I_LAG, I_Q, I_QD, I_T, I_TH, I_W, LinkGeometry, TetherState, TetherTangent, TetheredVehicle};
use crate::multirotor::{Multirotor, MultirotorBatch};
use hitch_core::lanes::{
    self, BatchPlant, LANES, LaneState, LaneTangent, Lanes, Real, V3, add, axpy, scale, sub,
};
use hitch_core::{Actuation, Environment, so3};
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};
use std::sync::Arc;

/// [`LANES`] tethered plants' parameters side by side.
#[derive(Debug, Clone)]
pub struct TetherBatch {
    vehicle: MultirotorBatch,
    mass: Lanes,
    jbar: Lanes,
    taubar: Lanes,
    /// `m l_min² 10⁻⁶`: the floor of `M`'s vanishing entries.
    floor: Lanes,
    /// The lag's time constant, when every plant has one.
    lag: Option<Lanes>,
    /// Every plant on the same platform motion ([`hitch_core::tether::PlatformMotion::same_as`]): at a time shared
    /// by the lanes, the platform's state is evaluated once, for all of them.
    shared_platform: bool,
}

/// A batch's state in lanes: time, `q`, `q̇`, attitude `[i, j, k, w]`, body rate, the lagged
/// wrench. The rotor speeds do not move under ideal commands and stay per plant.
#[derive(Clone, Copy)]
struct StateLanes {
    t: Lanes,
    q: V3<Lanes>,
    qd: V3<Lanes>,
    att: [Lanes; 4],
    w: V3<Lanes>,
    wrench: [Lanes; 4],
}

/// A batch's tangent in lanes: the blocks of [`TetherTangent`] but the rotor speeds' (zero
/// under ideal commands).
#[derive(Clone, Copy)]
struct TangentLanes {
    dt: Lanes,
    dq: V3<Lanes>,
    dqd: V3<Lanes>,
    dth: V3<Lanes>,
    dw: V3<Lanes>,
    dwrench: [Lanes; 4],
}

/// Lanes of one per-lane scalar.
#[inline(always)]
fn each(f: impl Fn(usize) -> f64) -> Lanes {
    Lanes::new(std::array::from_fn(f))
}

impl LaneTangent for TangentLanes {
    #[inline(always)]
    fn scaled(&self, k: Lanes) -> Self {
        Self {
            dt: self.dt * k,
            dq: scale(&self.dq, k),
            dqd: scale(&self.dqd, k),
            dth: scale(&self.dth, k),
            dw: scale(&self.dw, k),
            dwrench: scale(&self.dwrench, k),
        }
    }

    #[inline(always)]
    fn axpy(&self, k: Lanes, o: &Self) -> Self {
        Self {
            dt: self.dt + o.dt * k,
            dq: axpy(&self.dq, k, &o.dq),
            dqd: axpy(&self.dqd, k, &o.dqd),
            dth: axpy(&self.dth, k, &o.dth),
            dw: axpy(&self.dw, k, &o.dw),
            dwrench: axpy(&self.dwrench, k, &o.dwrench),
        }
    }

    /// `dexp⁻¹`, as `TetherState::dexp_inv`: the attitude block of `v` mapped by `J_r⁻¹(δθ)`.
    #[inline(always)]
    fn dexp_inv(&self, mut v: Self) -> Self {
        v.dth = so3::right_jacobian_inv_mul_lanes(&self.dth, &v.dth);
        v
    }
}

impl StateLanes {
    fn of(xs: &[TetherState; LANES]) -> Self {
        Self {
            t: each(|l| xs[l].t),
            q: lanes::gather(|l| xs[l].q.into()),
            qd: lanes::gather(|l| xs[l].q_dot.into()),
            att: lanes::gather(|l| xs[l].q_wb.coords.into()),
            w: lanes::gather(|l| xs[l].w_b.into()),
            wrench: lanes::gather(|l| xs[l].wrench.into()),
        }
    }
}

impl LaneState for StateLanes {
    type Tangent = TangentLanes;
    /// `x ⊕ δ`, as `TetherState::retract`.
    #[inline(always)]
    fn retract(&self, d: &TangentLanes) -> Self {
        Self {
            t: self.t + d.dt,
            q: add(&self.q, &d.dq),
            qd: add(&self.qd, &d.dqd),
            att: so3::compose_lanes(&self.att, &d.dth),
            w: add(&self.w, &d.dw),
            wrench: add(&self.wrench, &d.dwrench),
        }
    }
}

/// The exogenous inputs of a batched step: the commanded wrench `[T, τ]`, the external force
/// (world) and torque (body), gravity.
struct Inputs {
    cmd: [Lanes; 4],
    f_ext: V3<Lanes>,
    tau_ext: V3<Lanes>,
    g: Lanes,
}

impl TetherBatch {
    /// The commanded wrenches when every lane's actuation is ideal.
    fn commands(us: [&Actuation; LANES]) -> Option<[Lanes; 4]> {
        let mut c = [[0.0; 4]; LANES];
        for (cl, u) in c.iter_mut().zip(us) {
            match u {
                Actuation::ThrustTorque(t) => *cl = [t.thrust, t.torque_b.x, t.torque_b.y, t.torque_b.z],
                Actuation::Rotors(_) => return None,
            }
        }
        Some(lanes::gather(|l| c[l]))
    }

    fn inputs(us: [&Actuation; LANES], envs: [&Environment; LANES]) -> Option<Inputs> {
        Some(Inputs {
            cmd: Self::commands(us)?,
            f_ext: lanes::gather(|l| envs[l].ext.force.into()),
            tau_ext: lanes::gather(|l| envs[l].ext.torque.into()),
            g: each(|l| envs[l].gravity),
        })
    }

    /// The vector field at `x`: `TetheredVehicle::derivative` (its `fill_geometry` and
    /// `accelerations`) operation for operation, the rotor speeds' rates left out (zero).
    #[inline(always)]
    fn field(&self, plants: [&TetheredVehicle; LANES], x: &StateLanes, u: &Inputs) -> TangentLanes {
        self.field_at::<false>(plants, x, u).0
    }

    /// [`Self::field`] and, with `BODY`, the vehicle's world position and velocity at `x`
    /// (`fill_geometry`'s `p_w` and `v_w`, operation for operation; zeros without).
    #[inline(always)]
    fn field_at<const BODY: bool>(
        &self,
        plants: [&TetheredVehicle; LANES],
        x: &StateLanes,
        u: &Inputs,
    ) -> (TangentLanes, [V3<Lanes>; 2]) {
        let (a_c, w_c, wd_c, q_c, [p_c, v_c]) = self.platform_lanes::<BODY>(plants, x.t);
        let r_c = lanes::rotation(&q_c);
        let ((sp, cp), (sd, cd)) = (Real::sin_cos(x.q[1]), Real::sin_cos(x.q[2]));
        let (l, ld, phid, deltad) = (x.q[0], x.qd[0], x.qd[1], x.qd[2]);
        let (m, zero, two) = (self.mass, Lanes::splat(0.0), Lanes::splat(2.0));
        let d = [cd * cp, -sd, cd * sp];
        let d_phi = [-cd * sp, zero, cd * cp];
        let d_delta = [-sd * cp, -cd, -sd * sp];
        let d_pp = [-cd * cp, zero, -cd * sp];
        let d_pd = [sd * sp, zero, -sd * cp];
        let d_dd = d.map(|v| -v);
        // J_q's columns, and so Jᵀ's rows; J_q's rows.
        let jt = [d, scale(&d_phi, l), scale(&d_delta, l)];
        let jq: [V3<Lanes>; 3] = std::array::from_fn(|r| [jt[0][r], jt[1][r], jt[2][r]]);
        let s = scale(&d, l);
        let s_dot = lanes::mat_vec(&jq, &x.qd);
        let jdot_qdot = add(
            &scale(&add(&scale(&d_phi, phid), &scale(&d_delta, deltad)), two * ld),
            &scale(
                &add(
                    &add(&scale(&d_pp, phid * phid), &scale(&d_pd, two * phid * deltad)),
                    &scale(&d_dd, deltad * deltad),
                ),
                l,
            ),
        );
        let inner = add(
            &add(&jdot_qdot, &scale(&lanes::cross(&w_c, &s_dot), two)),
            &lanes::cross(&w_c, &lanes::cross(&w_c, &s)),
        );
        let c = scale(&lanes::mat_vec(&jt, &inner), m);
        let up = lanes::mat_vec(&jt, &lanes::mat_tr_vec(&r_c, &[zero, zero, Lanes::splat(1.0)]));
        let n =
            scale(&lanes::mat_vec(&jt, &add(&lanes::mat_tr_vec(&r_c, &a_c), &lanes::cross(&wd_c, &s))), m);
        let mm =
            [m + self.jbar, Real::max(m * l * l * cd * cd, self.floor), Real::max(m * l * l, self.floor)];
        // The vehicle's loads under the wrench it sees (the lag's state, or the command).
        let wrench = if self.lag.is_some() { x.wrench } else { u.cmd };
        let rot = lanes::rotation(&x.att);
        let f_w = add(&lanes::mat_vec(&rot, &[zero, zero, wrench[0]]), &u.f_ext);
        let tau = add(&[wrench[1], wrench[2], wrench[3]], &u.tau_ext);
        let gr = scale(&up, m * u.g);
        let w = [-self.taubar, zero, zero];
        let qu = lanes::mat_tr_vec(&jq, &lanes::mat_tr_vec(&r_c, &f_w));
        let num = sub(&sub(&sub(&sub(&qu, &c), &gr), &n), &w);
        let q_ddot = [num[0] / mm[0], num[1] / mm[1], num[2] / mm[2]];
        let dwrench = match self.lag {
            Some(tau_lag) => sub(&u.cmd, &x.wrench).map(|v| v / tau_lag),
            None => [zero; 4],
        };
        let body = if BODY {
            [
                add(&p_c, &lanes::mat_vec(&r_c, &s)),
                add(&v_c, &lanes::mat_vec(&r_c, &add(&lanes::cross(&w_c, &s), &s_dot))),
            ]
        } else {
            [[zero; 3]; 2]
        };
        let k = TangentLanes {
            dt: Lanes::splat(1.0),
            dq: x.qd,
            dqd: q_ddot,
            dth: x.w,
            dw: self.vehicle.angular_acceleration(&x.w, &tau),
            dwrench,
        };
        (k, body)
    }

    /// The platform's state at each lane's clock `t`, in lanes: `p̈_C`, `ω_C`, `ω̇_C`, `R_C`'s
    /// quaternion and, with `BODY`, `p_C` and `ṗ_C` (zeros without). On one motion at one
    /// time, the first plant's state is every plant's; the others keep it at the step's end
    /// state (`BODY`), as they would have computed it: their sensors and the next step ask
    /// for it there.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn platform_lanes<const BODY: bool>(
        &self,
        plants: [&TetheredVehicle; LANES],
        t: Lanes,
    ) -> (V3<Lanes>, V3<Lanes>, V3<Lanes>, [Lanes; 4], [V3<Lanes>; 2]) {
        let ts = t.to_array();
        let zero = [Lanes::splat(0.0); 3];
        if self.shared_platform && ts.iter().all(|t| t.to_bits() == ts[0].to_bits()) {
            let pf = plants[0].platform_at(ts[0]);
            if BODY {
                // (A plant given in more than one lane already has it, and its cache is
                // borrowed here.)
                for (p, t) in plants.iter().zip(ts).skip(1).filter(|(p, _)| !std::ptr::eq(**p, plants[0])) {
                    p.keep_platform(t, &pf);
                }
            }
            let v = |v: &Vector3<f64>| [Lanes::splat(v.x), Lanes::splat(v.y), Lanes::splat(v.z)];
            let q = pf.q_wc.coords;
            let body = if BODY { [v(&pf.p_w[0]), v(&pf.p_w[1])] } else { [zero; 2] };
            return (
                v(&pf.p_w[2]),
                v(&pf.w_c[0]),
                v(&pf.w_c[1]),
                [Lanes::splat(q.x), Lanes::splat(q.y), Lanes::splat(q.z), Lanes::splat(q.w)],
                body,
            );
        }
        let (mut a_c, mut w_c, mut wd_c, mut q_c) =
            ([[0.0; 3]; LANES], [[0.0; 3]; LANES], [[0.0; 3]; LANES], [[0.0; 4]; LANES]);
        let (mut p_c, mut v_c) = ([[0.0; 3]; LANES], [[0.0; 3]; LANES]);
        for l in 0..LANES {
            let pf = plants[l].platform_at(ts[l]);
            a_c[l] = pf.p_w[2].into();
            w_c[l] = pf.w_c[0].into();
            wd_c[l] = pf.w_c[1].into();
            q_c[l] = pf.q_wc.coords.into();
            if BODY {
                p_c[l] = pf.p_w[0].into();
                v_c[l] = pf.p_w[1].into();
            }
        }
        let body = if BODY { [lanes::gather(|l| p_c[l]), lanes::gather(|l| v_c[l])] } else { [zero; 2] };
        (
            lanes::gather(|l| a_c[l]),
            lanes::gather(|l| w_c[l]),
            lanes::gather(|l| wd_c[l]),
            lanes::gather(|l| q_c[l]),
            body,
        )
    }

    /// `rk4_step` of the lanes, every stage in lanes: the operations of
    /// [`hitch_core::integrate::rk4_step`] on `TetherState`, lane by lane.
    fn rk4(
        &self,
        plants: [&TetheredVehicle; LANES],
        xs: &[TetherState; LANES],
        h: f64,
        u: &Inputs,
        (us, envs): ([&Actuation; LANES], [&Environment; LANES]),
    ) -> [TetherState; LANES] {
        // The first stage is the field at the step's start: its l̈ is what a probe of the step
        // asks the plant for (TetheredVehicle::link_acceleration).
        let mut start = None;
        let x1 = lanes::rk4_in_lanes(&StateLanes::of(xs), h, |s| {
            let k = self.field(plants, s, u);
            start.get_or_insert(k.dqd[0]);
            k
        });
        // And the field at the end state, under the step's command: the slack check's link
        // force and the vehicle's pose there (`handle_events`, `vehicle`), in lanes here where
        // each plant would otherwise fill its whole geometry alone.
        let (end, [p_w, v_w]) = self.field_at::<true>(plants, &x1, u);
        let (end_l_dd, p_w, v_w) = (end.dqd[0].to_array(), lanes::scatter(&p_w), lanes::scatter(&v_w));
        let (t, q, qd, att, w, wrench) = (
            x1.t.to_array(),
            lanes::scatter(&x1.q),
            lanes::scatter(&x1.qd),
            lanes::scatter(&x1.att),
            lanes::scatter(&x1.w),
            lanes::scatter(&x1.wrench),
        );
        let out: [TetherState; LANES] = std::array::from_fn(|l| TetherState {
            t: t[l],
            q: q[l].into(),
            q_dot: qd[l].into(),
            q_wb: UnitQuaternion::new_unchecked(Quaternion::new(att[l][3], att[l][0], att[l][1], att[l][2])),
            w_b: w[l].into(),
            // Their rates are zero: the retraction adds a zero (which turns a −0 into +0).
            rotor_speeds: xs[l].rotor_speeds.map(|r| r + 0.0),
            wrench: Vector4::from(wrench[l]),
            flags: xs[l].flags,
        });
        let start = start.map(|l_dd| l_dd.to_array());
        for l in 0..LANES {
            plants[l].note(
                start.and_then(|a| NotedAccel::at(&xs[l], us[l], envs[l], a[l])),
                NotedAccel::at(&out[l], us[l], envs[l], end_l_dd[l]),
                (LinkGeometry::key_of(&out[l]), p_w[l].into(), v_w[l].into()),
            );
        }
        out
    }
}

impl BatchPlant for TetheredVehicle {
    type Batch = TetherBatch;

    fn batch(plants: [&Self; LANES]) -> Option<TetherBatch> {
        let vehicle = Multirotor::batch(plants.map(|p| &p.vehicle))?;
        let lagged = plants.map(|p| p.params.wrench_lag > 0.0);
        if vehicle.body_drag() || lagged.iter().any(|&g| g != lagged[0]) {
            return None;
        }
        let s = |f: fn(&TetheredVehicle) -> f64| each(|l| f(plants[l]));
        Some(TetherBatch {
            vehicle,
            mass: s(|p| p.vehicle.params().mass),
            jbar: s(|p| p.jbar),
            taubar: s(|p| p.taubar),
            floor: s(|p| p.vehicle.params().mass * p.params.min_length * p.params.min_length * 1e-6),
            lag: lagged[0].then(|| s(|p| p.params.wrench_lag)),
            shared_platform: plants.iter().all(|p| {
                Arc::ptr_eq(&p.platform, &plants[0].platform) || p.platform.same_as(&*plants[0].platform)
            }),
        })
    }

    fn derivative_lanes(
        batch: &TetherBatch,
        plants: [&Self; LANES],
        _t: f64,
        xs: &[TetherState; LANES],
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[TetherTangent; LANES]> {
        let d = batch.field(plants, &StateLanes::of(xs), &TetherBatch::inputs(us, envs)?);
        let (dq, dqd, dth, dw, dwr) = (
            lanes::scatter(&d.dq),
            lanes::scatter(&d.dqd),
            lanes::scatter(&d.dth),
            lanes::scatter(&d.dw),
            lanes::scatter(&d.dwrench),
        );
        let dt = d.dt.to_array();
        Some(std::array::from_fn(|l| {
            let mut t = TetherTangent::zeros();
            t[I_T] = dt[l];
            t.fixed_rows_mut::<3>(I_Q).copy_from(&Vector3::from(dq[l]));
            t.fixed_rows_mut::<3>(I_QD).copy_from(&Vector3::from(dqd[l]));
            t.fixed_rows_mut::<3>(I_TH).copy_from(&Vector3::from(dth[l]));
            t.fixed_rows_mut::<3>(I_W).copy_from(&Vector3::from(dw[l]));
            // The rotor speeds' rates stay zero: ideal commands do not move them.
            t.fixed_rows_mut::<4>(I_LAG).copy_from(&Vector4::from(dwr[l]));
            t
        }))
    }

    fn rk4_step_lanes(
        batch: &TetherBatch,
        plants: [&Self; LANES],
        _t: f64,
        xs: &[TetherState; LANES],
        h: f64,
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[TetherState; LANES]> {
        Some(batch.rk4(plants, xs, h, &TetherBatch::inputs(us, envs)?, (us, envs)))
    }
}

/// `l̈` at a state, command and environment where a batched step evaluated the field, with
/// the bits of what it was found at.
#[derive(Debug, Clone, Copy)]
pub(super) struct NotedAccel {
    pub(super) key: [u64; 40],
    pub(super) l_ddot: f64,
}

impl NotedAccel {
    /// The note of `l_ddot` at `(x, u, env)`; `None` for rotor commands.
    fn at(x: &TetherState, u: &Actuation, env: &Environment, l_ddot: f64) -> Option<Self> {
        field_key(x, u, env).map(|key| Self { key, l_ddot })
    }
}

/// The vehicle's world position and velocity at a state, with the bits of its `t`, `q`, `q̇`
/// (they depend on nothing else).
pub(super) type NotedBody = ([u64; 7], Vector3<f64>, Vector3<f64>);

/// What batched steps leave each plant of what they computed in lanes: `l̈` at the last step's
/// start and at its end state (both under the step's command and environment), and the
/// vehicle's pose at the last two steps' end states (`body[1]` the last; `body[0]` where the last
/// step started, which the step's probes read after it).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Noted {
    pub(super) start: Option<NotedAccel>,
    pub(super) end: Option<NotedAccel>,
    pub(super) body: [Option<NotedBody>; 2],
}

/// The bits of everything the link's field reads at a state under an ideal command;
/// `None` for rotor commands (their steps are not batched).
pub(super) fn field_key(x: &TetherState, u: &Actuation, env: &Environment) -> Option<[u64; 40]> {
    let Actuation::ThrustTorque(c) = u else { return None };
    let v = [
        x.t,
        x.q.x,
        x.q.y,
        x.q.z,
        x.q_dot.x,
        x.q_dot.y,
        x.q_dot.z,
        x.q_wb.i,
        x.q_wb.j,
        x.q_wb.k,
        x.q_wb.w,
        x.w_b.x,
        x.w_b.y,
        x.w_b.z,
        x.rotor_speeds[0],
        x.rotor_speeds[1],
        x.rotor_speeds[2],
        x.rotor_speeds[3],
        x.rotor_speeds[4],
        x.rotor_speeds[5],
        x.rotor_speeds[6],
        x.rotor_speeds[7],
        x.wrench[0],
        x.wrench[1],
        x.wrench[2],
        x.wrench[3],
        c.thrust,
        c.torque_b.x,
        c.torque_b.y,
        c.torque_b.z,
        env.gravity,
        env.wind_w.x,
        env.wind_w.y,
        env.wind_w.z,
        env.ext.force.x,
        env.ext.force.y,
        env.ext.force.z,
        env.ext.torque.x,
        env.ext.torque.y,
        env.ext.torque.z,
    ];
    Some(v.map(f64::to_bits))
}

#[cfg(test)]
mod tests;
