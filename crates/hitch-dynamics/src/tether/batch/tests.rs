//! The batch's tests: each lane bit for bit its plant alone, the notes it leaves, shared motions.

use super::*;
use crate::params;
use crate::platform::{RectanglePatrol, ShipDeck};
use crate::test_draw::Draw;
use crate::tether::TetherParams;
use hitch_core::tether::PlatformMotion;
use hitch_core::{Plant, RotorThrusts, ThrustTorqueCmd, Wrench};

/// Four tethered vehicles with their own parameters and platforms (patrols and ship decks),
/// states at their own times (so each lane's platform is somewhere else), ideal commands and
/// environments.
fn lanes_of(
    d: &mut Draw,
    lag: f64,
) -> ([TetheredVehicle; LANES], [TetherState; LANES], [Actuation; LANES], [Environment; LANES]) {
    let plants = std::array::from_fn(|l| {
        let mut p = params::tognon_tether();
        p.mass *= 1.0 + 0.1 * d.next();
        p.inertia *= 1.0 + 0.1 * d.next();
        let tp = TetherParams {
            winch_inertia: 0.15 * (1.0 + 0.2 * d.next()),
            winch_radius: 0.2 * (1.0 + 0.1 * d.next()),
            winch_torque: -1.0 + 0.3 * d.next(),
            wrench_lag: lag * (1.0 + 0.5 * d.next()),
            ..TetherParams::paper()
        };
        let platform: Arc<dyn PlatformMotion> = if l % 2 == 0 {
            Arc::new(RectanglePatrol::paper())
        } else {
            Arc::new(ShipDeck { speed: 1.0 + d.next(), heading: d.next(), ..ShipDeck::moderate_sea() })
        };
        TetheredVehicle::new(Multirotor::new(p).unwrap(), tp, platform).unwrap()
    });
    let xs = std::array::from_fn(|l: usize| {
        let v: &TetheredVehicle = &plants[l];
        let q = Vector3::new(2.0 + d.next(), 1.0 + 0.5 * d.next(), 0.6 * d.next());
        let mut x = v.state(
            q,
            d.v3(0.5),
            UnitQuaternion::from_euler_angles(0.3 * d.next(), 0.3 * d.next(), 3.0 * d.next()),
            15.0,
        );
        x.t = 30.0 * (1.0 + d.next());
        x.w_b = d.v3(2.0);
        x.wrench = Vector4::new(14.0 + d.next(), 0.1 * d.next(), 0.1 * d.next(), 0.05 * d.next());
        x
    });
    let us = std::array::from_fn(|_| {
        Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 15.0 + 3.0 * d.next(), torque_b: d.v3(0.2) })
    });
    let envs = std::array::from_fn(|_| Environment {
        gravity: 9.80665 + 0.01 * d.next(),
        wind_w: d.v3(3.0),
        ext: Wrench { force: d.v3(0.5), torque: d.v3(1e-2) },
    });
    (plants, xs, us, envs)
}

/// One batched RK4 step of `xs` by `h` from time 0.
fn step(
    batch: &TetherBatch,
    plants: [&TetheredVehicle; LANES],
    xs: &[TetherState; LANES],
    h: f64,
    us: &[Actuation; LANES],
    envs: &[Environment; LANES],
) -> [TetherState; LANES] {
    TetheredVehicle::rk4_step_lanes(batch, plants, 0.0, xs, h, refs(us), refs(envs)).expect("ideal commands")
}

/// Every number of a state, as bits (so that −0 and +0 differ).
fn state_bits(x: &TetherState) -> Vec<u64> {
    std::iter::once(x.t)
        .chain(x.q.iter().chain(&x.q_dot).chain(x.q_wb.coords.iter()).chain(&x.w_b).copied())
        .chain(x.rotor_speeds)
        .chain(x.wrench.iter().copied())
        .map(f64::to_bits)
        .collect()
}

fn refs<T>(a: &[T; LANES]) -> [&T; LANES] {
    std::array::from_fn(|l| &a[l])
}

#[test]
fn each_lane_of_a_batch_is_its_plant_alone_bit_for_bit() {
    let mut d = Draw(0x7e7e_0123_4567_89ab);
    for lag in [0.0, 0.2] {
        for _ in 0..100 {
            let (plants, xs, us, envs) = lanes_of(&mut d, lag);
            let batch = TetheredVehicle::batch(refs(&plants)).expect("ideal, drag-free vehicles");
            let got =
                TetheredVehicle::derivative_lanes(&batch, refs(&plants), 0.0, &xs, refs(&us), refs(&envs))
                    .expect("ideal commands");
            for l in 0..LANES {
                let want = plants[l].derivative(0.0, &xs[l], &us[l], &envs[l]);
                let bits = |v: &TetherTangent| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got[l]), bits(&want), "lag {lag}, lane {l}");
            }
        }
    }
}

#[test]
fn a_batched_rk4_step_is_each_plants_step_alone_bit_for_bit() {
    use hitch_core::integrate::rk4_step;
    let mut d = Draw(0x0b1a_57ed);
    // Steps small and large enough for the SO(3) maps' series and closed forms (body rates
    // to 2 rad/s: 0.02 rad per step above h = 10 ms).
    for (lag, h) in [(0.0, 1e-3), (0.2, 1e-3), (0.0, 2e-2), (0.2, 1.5e-2)] {
        for _ in 0..50 {
            let (plants, xs, us, envs) = lanes_of(&mut d, lag);
            let batch = TetheredVehicle::batch(refs(&plants)).unwrap();
            let got = step(&batch, refs(&plants), &xs, h, &us, &envs);
            for l in 0..LANES {
                let want = rk4_step(0.0, &xs[l], h, |t, x| plants[l].derivative(t, x, &us[l], &envs[l]));
                assert_eq!(state_bits(&got[l]), state_bits(&want), "lag {lag}, h {h}, lane {l}");
                assert_eq!(got[l].flags, want.flags);
            }
        }
    }
}

#[test]
fn consecutive_batched_steps_under_new_commands_are_each_plants_steps_alone_bit_for_bit() {
    // Each step starts where the last ended, under a new command (the notes of the last
    // step then describe this one's start); one step starts elsewhere in one lane.
    use hitch_core::integrate::rk4_step;
    let mut d = Draw(0xc0ffee);
    for lag in [0.0, 0.2] {
        let (plants, mut xs, mut us, envs) = lanes_of(&mut d, lag);
        let batch = TetheredVehicle::batch(refs(&plants)).unwrap();
        let mut alone = xs;
        for k in 0..30 {
            for (l, u) in us.iter_mut().enumerate() {
                *u = Actuation::ThrustTorque(ThrustTorqueCmd {
                    thrust: 15.0 + 3.0 * d.next(),
                    torque_b: d.v3(0.2),
                });
                if k == 17 && l == 2 {
                    xs[l].q.y += 1e-3;
                    alone[l].q.y += 1e-3;
                }
            }
            xs = step(&batch, refs(&plants), &xs, 1e-3, &us, &envs);
            for l in 0..LANES {
                alone[l] =
                    rk4_step(0.0, &alone[l], 1e-3, |t, x| plants[l].derivative(t, x, &us[l], &envs[l]));
                assert_eq!(state_bits(&xs[l]), state_bits(&alone[l]), "lag {lag}, step {k}, lane {l}");
            }
        }
    }
}

#[test]
fn plants_on_one_motion_share_its_state_and_step_each_as_alone_bit_for_bit() {
    use hitch_core::integrate::rk4_step;
    let mut d = Draw(0x5a3e_d0c4);
    for motion in 0..2 {
        for _ in 0..20 {
            let (plants, mut xs, us, envs) = lanes_of(&mut d, 0.0);
            // Equal motions, as values (two of them also as one Arc), at one time.
            let shared: Arc<dyn PlatformMotion> = if motion == 0 {
                Arc::new(RectanglePatrol::paper())
            } else {
                Arc::new(ShipDeck { speed: 1.5, heading: 0.3, ..ShipDeck::moderate_sea() })
            };
            let plants: [TetheredVehicle; LANES] = std::array::from_fn(|l| {
                let p: Arc<dyn PlatformMotion> = match (l, motion) {
                    (0 | 1, _) => shared.clone(),
                    (_, 0) => Arc::new(RectanglePatrol::paper()),
                    _ => Arc::new(ShipDeck { speed: 1.5, heading: 0.3, ..ShipDeck::moderate_sea() }),
                };
                let v = &plants[l];
                TetheredVehicle::new(v.vehicle_model().clone(), *v.params(), p).unwrap()
            });
            let t = 40.0 * d.next().abs();
            xs.iter_mut().for_each(|x| x.t = t);
            let batch = TetheredVehicle::batch(refs(&plants)).unwrap();
            assert!(batch.shared_platform);
            let got = step(&batch, refs(&plants), &xs, 1e-3, &us, &envs);
            for l in 0..LANES {
                let lone = TetheredVehicle::new(
                    plants[l].vehicle_model().clone(),
                    *plants[l].params(),
                    plants[l].platform().clone(),
                )
                .unwrap();
                let want = rk4_step(0.0, &xs[l], 1e-3, |t, x| lone.derivative(t, x, &us[l], &envs[l]));
                assert_eq!(state_bits(&got[l]), state_bits(&want), "motion {motion}, lane {l}");
                // Each plant keeps the state at the step's end, as its own would be.
                let (a, b) = (plants[l].platform_state(got[l].t), lone.platform_state(got[l].t));
                assert_eq!(format!("{a:?}"), format!("{b:?}"));
            }
        }
    }
    // One plant in every lane (the batch's API allows it): the same steps.
    let (plants, xs, us, envs) = lanes_of(&mut d, 0.0);
    let one = [&plants[0]; LANES];
    let xs = [xs[0]; LANES];
    let batch = TetheredVehicle::batch(one).unwrap();
    assert!(batch.shared_platform);
    let got = TetheredVehicle::rk4_step_lanes(&batch, one, 0.0, &xs, 1e-3, refs(&us), refs(&envs)).unwrap();
    for l in 0..LANES {
        let want = rk4_step(0.0, &xs[l], 1e-3, |t, x| plants[0].derivative(t, x, &us[l], &envs[l]));
        assert_eq!(state_bits(&got[l]), state_bits(&want), "lane {l}");
    }
    // Another motion in one lane: each evaluates its own.
    let (plants, ..) = lanes_of(&mut d, 0.0);
    assert!(!TetheredVehicle::batch(refs(&plants)).unwrap().shared_platform);
}

#[test]
fn a_batched_step_leaves_each_plant_its_link_acceleration_and_end_pose() {
    // After a batched step, each plant answers link_acceleration at the step's start, and
    // link_force and its vehicle's pose at the end state, with its own field's and
    // geometry's values, bit for bit, whether from the batch's note or computed; at another
    // command it computes afresh.
    let mut d = Draw(0x57a7);
    for lag in [0.0, 0.2] {
        for _ in 0..50 {
            let (plants, xs, us, envs) = lanes_of(&mut d, lag);
            let lone: [_; LANES] = std::array::from_fn(|l| plants[l].link_dynamics(&xs[l], &us[l], &envs[l]));
            let batch = TetheredVehicle::batch(refs(&plants)).unwrap();
            let x1 = step(&batch, refs(&plants), &xs, 1e-3, &us, &envs);
            for l in 0..LANES {
                // At the end state, under the step's command: the slack check's link force
                // and the vehicle's pose from the note are a fresh plant's, bit for bit.
                let fresh = plants[l].clone();
                *fresh.noted.borrow_mut() = Noted::default();
                let (noted_end, noted_body) = {
                    let n = plants[l].noted.borrow();
                    (n.end.expect("noted").key, n.body[1].expect("noted").0)
                };
                assert_eq!(Some(noted_end), field_key(&x1[l], &us[l], &envs[l]));
                assert_eq!(noted_body, LinkGeometry::key_of(&x1[l]));
                assert_eq!(
                    plants[l].link_force(&x1[l], &us[l], &envs[l]).to_bits(),
                    fresh.link_force(&x1[l], &us[l], &envs[l]).to_bits()
                );
                let (a, b) = (plants[l].vehicle(&x1[l]), fresh.vehicle(&x1[l]));
                let bits = |v: &nalgebra::Vector3<f64>| v.map(f64::to_bits);
                assert_eq!((bits(&a.p_w), bits(&a.v_w)), (bits(&b.p_w), bits(&b.v_w)), "lane {l}");
                let noted = plants[l].noted.borrow().start.map(|s| s.l_ddot).expect("noted");
                assert_eq!(noted.to_bits(), lone[l].q_ddot.x.to_bits(), "lane {l}");
                let (l_dd, f) = plants[l].link_acceleration(&xs[l], &us[l], &envs[l]);
                assert_eq!(
                    (l_dd.to_bits(), f.to_bits()),
                    (lone[l].q_ddot.x.to_bits(), lone[l].link_force.to_bits())
                );
                let Actuation::ThrustTorque(mut c) = us[l] else { unreachable!() };
                c.thrust += 1.0;
                let other = Actuation::ThrustTorque(c);
                let (l_dd2, _) = plants[l].link_acceleration(&xs[l], &other, &envs[l]);
                assert_eq!(
                    l_dd2.to_bits(),
                    plants[l].link_dynamics(&xs[l], &other, &envs[l]).q_ddot.x.to_bits()
                );
                if lag == 0.0 {
                    // (Through a lag the command moves the wrench, not l̈ at once.)
                    assert_ne!(l_dd2, l_dd, "another thrust, another l̈");
                }
            }
            // A second step: its start (the first one's end) keeps its noted pose, which
            // the step's probes read after it.
            step(&batch, refs(&plants), &x1, 1e-3, &us, &envs);
            for l in 0..LANES {
                let before = plants[l].noted.borrow().body[0].expect("kept").0;
                assert_eq!(before, LinkGeometry::key_of(&x1[l]));
                let fresh = plants[l].clone();
                *fresh.noted.borrow_mut() = Noted::default();
                let (a, b) = (plants[l].vehicle(&x1[l]), fresh.vehicle(&x1[l]));
                let bits = |v: &nalgebra::Vector3<f64>| v.map(f64::to_bits);
                assert_eq!((bits(&a.p_w), bits(&a.v_w)), (bits(&b.p_w), bits(&b.v_w)), "lane {l}");
            }
        }
    }
}

#[test]
fn a_batch_takes_ideal_commands_on_drag_free_vehicles_of_one_lag_only() {
    let mut d = Draw(11);
    let (mut plants, xs, mut us, envs) = lanes_of(&mut d, 0.0);
    let batch = TetheredVehicle::batch(refs(&plants)).unwrap();
    us[3] = Actuation::Rotors(RotorThrusts::from_slice(&[3.0; 4]).unwrap());
    assert!(
        TetheredVehicle::derivative_lanes(&batch, refs(&plants), 0.0, &xs, refs(&us), refs(&envs)).is_none()
    );
    assert!(
        TetheredVehicle::rk4_step_lanes(&batch, refs(&plants), 0.0, &xs, 1e-3, refs(&us), refs(&envs))
            .is_none()
    );
    // One lagged plant among unlagged ones, or a vehicle with body drag, fly alone.
    let rebuild = |v: &TetheredVehicle, p: crate::MultirotorParams, tp: TetherParams| {
        TetheredVehicle::new(Multirotor::new(p).unwrap(), tp, v.platform().clone()).unwrap()
    };
    let lagged = rebuild(
        &plants[1],
        plants[1].vehicle_model().params().clone(),
        TetherParams { wrench_lag: 0.1, ..*plants[1].params() },
    );
    let saved = std::mem::replace(&mut plants[1], lagged);
    assert!(TetheredVehicle::batch(refs(&plants)).is_none());
    let mut p = saved.vehicle_model().params().clone();
    p.drag_linear = Vector3::new(0.1, 0.1, 0.2);
    plants[1] = rebuild(&saved, p, *saved.params());
    assert!(TetheredVehicle::batch(refs(&plants)).is_none());
}
