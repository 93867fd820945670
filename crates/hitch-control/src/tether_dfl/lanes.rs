//! [`TetherDfl`]'s four updates in lanes (`Controller::update_lanes`): the inputs of four
//! controllers gathered into lanes, [`law::law`] once, each lane's outputs taken by its own
//! controller.

use super::law::{self, LawIn, LawOut};
use super::{TetherDfl, YAW_ROW_MIN, advance, conditioned, thrust_too_small};
use hitch_core::lanes::{LANES, Lanes, Real, gather, rotation};
use hitch_core::tether::{LinkCoordinates, PlatformState, SeriesModel, SeriesPlatform, TetherReference};
use hitch_core::{Controller, RigidBodyState, SignalSet, ThrustTorqueCmd};
use nalgebra::Vector3;

impl TetherDfl {
    /// [`Controller::update_lanes`]: the four steps in lanes when every one of them is an
    /// ordinary step (signals present, past its first update, at a later time, no singularity);
    /// `None` otherwise, before any controller changes. Each lane gives its controller's
    /// `update` bit for bit.
    pub(super) fn control_lanes(
        ctrls: [&mut Self; LANES],
        t: [f64; LANES],
        x: [&RigidBodyState; LANES],
        aux: [&<<Self as Controller>::Aux as SignalSet>::Data; LANES],
        r: [&TetherReference; LANES],
    ) -> Option<[ThrustTorqueCmd; LANES]> {
        let mut cs = [LinkCoordinates { q: Vector3::zeros(), q_dot: Vector3::zeros() }; LANES];
        let mut pfs = [PlatformState::at_rest(Vector3::zeros(), nalgebra::UnitQuaternion::identity()); LANES];
        let mut h = [0.0; LANES];
        for l in 0..LANES {
            let (Some(c), Some(pf)) = aux[l] else { return None };
            let t0 = ctrls[l].last_t.filter(|t0| t[l] > *t0)?;
            (cs[l], pfs[l], h[l]) = (c.value, pf.value, t[l] - t0);
        }
        // (Generic helpers, inlined: a `&dyn Fn` here would cost a call per lane.)
        fn ln(f: impl Fn(usize) -> f64) -> Lanes {
            Lanes::new(std::array::from_fn(f))
        }
        fn v3(f: impl Fn(usize) -> [f64; 3]) -> [Lanes; 3] {
            gather(f)
        }
        let q = v3(|l| cs[l].q.into());
        // Real's, not wide's own f64x4::sin_cos (another algorithm, other bits).
        let (sp, cp) = Real::sin_cos(q[1]);
        let (sd, cd) = Real::sin_cos(q[2]);
        let (tt, td) = advance(
            ln(|l| ctrls[l].thrust),
            ln(|l| ctrls[l].thrust_rate),
            ln(|l| ctrls[l].thrust_acc),
            Lanes::new(h),
        );
        let (l_, cd_, tt_) = (q[0].to_array(), cd.to_array(), tt.to_array());
        if (0..LANES).any(|l| !conditioned(l_[l], cd_[l]) || thrust_too_small(tt_[l], &ctrls[l].model)) {
            return None;
        }
        // Integral action in all four or none (a mix flies lane by lane).
        let with_integral = ctrls[0].gains.integral_pole.is_some();
        if ctrls.iter().any(|c| c.gains.integral_pole.is_some() != with_integral) {
            return None;
        }
        let sm: [SeriesModel<f64>; LANES] = std::array::from_fn(|l| SeriesModel::of(&ctrls[l].model));
        let spf: [SeriesPlatform<f64>; LANES] = std::array::from_fn(|l| SeriesPlatform::of(&pfs[l]));
        let rot: [[[f64; 3]; 3]; LANES] = std::array::from_fn(|l| rotation(&x[l].q_wb.coords.into()));
        let out = law::law(&LawIn {
            model: SeriesModel {
                mass: ln(|l| sm[l].mass),
                jbar: ln(|l| sm[l].jbar),
                taubar: ln(|l| sm[l].taubar),
                gravity: ln(|l| sm[l].gravity),
            },
            inertia: v3(|l| ctrls[l].model.inertia.into()),
            k_q: std::array::from_fn(|c| gather(|l| ctrls[l].gains.k_q[c])),
            k_yaw: gather(|l| ctrls[l].gains.k_yaw),
            integral: with_integral.then(|| (v3(|l| ctrls[l].gains.k_int), v3(|l| ctrls[l].integral.into()))),
            thrust: tt,
            thrust_rate: td,
            rot: std::array::from_fn(|i| v3(|l| rot[l][i])),
            w: v3(|l| x[l].w_b.into()),
            q,
            q_dot: v3(|l| cs[l].q_dot.into()),
            trig: ((sp, cp), (sd, cd)),
            pf: SeriesPlatform {
                r_c: std::array::from_fn(|i| v3(|l| spf[l].r_c[i])),
                p: std::array::from_fn(|k| v3(|l| spf[l].p[k])),
                w: std::array::from_fn(|k| v3(|l| spf[l].w[k])),
            },
            r_q: std::array::from_fn(|k| v3(|l| r[l].q[k].into())),
            r_yaw: gather(|l| r[l].yaw),
        });
        let h_z = out.h_z.to_array();
        if h_z.iter().any(|v| v.abs() < YAW_ROW_MIN) {
            return None;
        }
        let (td_, acc_, lf_) = (td.to_array(), out.thrust_acc.to_array(), out.link_force.to_array());
        let lane3 = |v: &[Lanes; 3], l: usize| [v[0].to_array()[l], v[1].to_array()[l], v[2].to_array()[l]];
        let xi_yaw = out.xi_yaw.map(|v| v.to_array());
        let mut it = ctrls.into_iter().enumerate();
        Some(std::array::from_fn(|_| {
            let (l, c) = it.next().expect("one controller per lane");
            (c.thrust, c.thrust_rate, c.last_t, c.step) = (tt_[l], td_[l], Some(t[l]), h[l]);
            c.finish(LawOut {
                thrust_acc: acc_[l],
                torque: lane3(&out.torque, l),
                xi: out.xi.map(|v| lane3(&v, l)),
                xi_yaw: [xi_yaw[0][l], xi_yaw[1][l]],
                q_dd: lane3(&out.q_dd, l),
                q_ddd: lane3(&out.q_ddd, l),
                v: lane3(&out.v, l),
                link_force: lf_[l],
                h_z: h_z[l],
            })
        }))
    }
}
