//! Property tests of every plant (proptest): random parameters within their valid ranges and
//! random initial conditions, flown for 1 s (2 s against a wall) under the generic SE(3)
//! controller, give finite states at every physics step and keep the plant's invariants:
//!
//! - multirotor: a unit attitude quaternion, rotor speeds within their limits;
//! - tether: the vehicle at distance `l` from the winch on a moving platform (the link's
//!   geometry), `l > 0`, a unit quaternion;
//! - slung load: the cable never longer than its length, exactly its length while taut, a unit
//!   cable direction and attitude;
//! - contact tool: a unilateral normal force and the soft-finger limits (friction, torsion,
//!   edge) on the limited wrench, zero wrench out of contact.
//!
//! The inputs come from a fixed seed (same inputs every run); `PROPTEST_CASES` sets how many.

use hitch_control::prelude::*;
use hitch_core::manifold::Manifold;
use hitch_core::{Plant, s2::S2};
use hitch_dynamics::contact_tool::{ContactTool, ContactToolParams, Surface, ToolParams};
use hitch_dynamics::platform::{AtRest, ShipDeck};
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::tether::{TetherParams, TetheredVehicle};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_sim::SimError;
use hitch_sim::harness::{DivergenceReason, SimConfig, Simulation, Termination};
use hitch_sim::probe::{Probe, ProbeContext, ProbeLog};
use hitch_trajectory::Hover;
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::sync::Arc;

/// Cases per property unless `PROPTEST_CASES` says otherwise; a fixed seed.
fn config() -> Config {
    let mut c = Config::default();
    if std::env::var("PROPTEST_CASES").is_err() {
        c.cases = 24;
    }
    c.rng_seed = RngSeed::Fixed(0x6869_7463_6800);
    c.failure_persistence = None;
    c
}

/// An invariant of plant `P` at time `t` and state `x`: `Err` says how it is broken.
type Check<P> = Box<dyn Fn(f64, &P, &<P as Plant>::State) -> Result<(), String>>;

/// A probe that checks a plant invariant after every physics step and keeps the first breach.
struct Watch<P: Plant> {
    check: Check<P>,
    breach: Option<String>,
    steps: u64,
}

impl<P: Plant> Watch<P> {
    fn new(check: impl Fn(f64, &P, &P::State) -> Result<(), String> + 'static) -> Self {
        Self { check: Box::new(check), breach: None, steps: 0 }
    }
}

impl<P: Plant, R, D> Probe<P, R, D> for Watch<P> {
    fn step(&mut self, _: &ProbeContext<'_, P, R, D>, _: Option<&mut ProbeLog<'_>>) -> Result<(), SimError> {
        Ok(())
    }
    fn limit(&mut self, t: f64, plant: &P, x: &P::State) -> Option<String> {
        self.steps += 1;
        if self.breach.is_none() {
            let r = if x.is_finite() { (self.check)(t, plant, x) } else { Err("a non-finite state".into()) };
            if let Err(e) = r {
                self.breach = Some(format!("t = {t:.4} s: {e}"));
            }
        }
        None
    }
}

fn quaternion_ok(q: &UnitQuaternion<f64>) -> Result<(), String> {
    let n = q.coords.norm();
    if (n - 1.0).abs() > 1e-9 {
        return Err(format!("|q_wb| = {n}"));
    }
    Ok(())
}

/// The run ended with finite states: it completed, or the harness's divergence check stopped
/// it (a controller that cannot hold this vehicle, an over-tilt) on a finite state; the probe
/// saw every step but such a last one.
fn ended_finite(run: &hitch_sim::RunResult, probed: u64) -> Result<(), TestCaseError> {
    match &run.termination {
        Termination::Completed => prop_assert_eq!(probed, run.steps),
        Termination::Diverged { reason, .. } => {
            prop_assert!(!matches!(reason, DivergenceReason::NonFinite), "{:?}", run.termination);
            prop_assert!(probed + 1 >= run.steps, "{probed} of {} steps probed", run.steps);
        }
        other => prop_assert!(false, "{other:?}"),
    }
    Ok(())
}

fn short_run() -> SimConfig {
    SimConfig { duration: 1.0, log_period: None, trace_period: None, ..SimConfig::default() }
}

/// A vehicle: mass, size, thrust-to-weight, motors and drag drawn within their valid ranges.
fn vehicle() -> impl Strategy<Value = MultirotorParams> {
    (0.2..4.0f64, 0.12..0.4f64, 1.8..3.5f64, 0.005..0.08f64, 0.005..0.03f64, 0.0..0.1f64).prop_map(
        |(mass, arm, twr, tau, kappa, drag)| {
            let w_max = 800.0;
            let k_thrust = twr * mass * hitch_core::GRAVITY / (4.0 * w_max * w_max);
            // A radius of gyration of 0.6 arm about x and y, 0.8 about z.
            let j = |r: f64| mass * (r * arm).powi(2);
            MultirotorParams {
                mass,
                inertia: Matrix3::from_diagonal(&Vector3::new(j(0.6), j(0.6), j(0.8))),
                arm_length: arm,
                k_thrust,
                k_torque: kappa * k_thrust,
                motor_tau: tau,
                rotor_speed_max: w_max,
                drag_quadratic: Vector3::new(drag, drag, 2.0 * drag),
                ..params::generic_1kg()
            }
        },
    )
}

fn v3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

/// SE(3) over the rotor allocation, with the true mass `mass` and the vehicle's inertia.
fn se3(p: &MultirotorParams, mass: f64) -> Then<Se3Controller, Allocator> {
    let model = VehicleModel::new(mass, p.inertia.diagonal()).unwrap();
    let quad = Multirotor::new(p.clone()).unwrap();
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn multirotor_states_stay_finite_with_a_unit_quaternion(
        p in vehicle(),
        dp in v3(0.5),
        v in v3(1.0),
        tilt in v3(0.5),
        w in v3(2.0),
    ) {
        let quad = Multirotor::new(p.clone()).unwrap();
        let target = Vector3::new(0.0, 0.0, 3.0);
        let mut x0 = quad.hover_state(target + dp);
        x0.body.v_w = v;
        x0.body.q_wb = UnitQuaternion::from_scaled_axis(tilt);
        x0.body.w_b = w;
        let w_max = p.rotor_speed_max;
        let watch = Watch::new(move |_, _: &Multirotor, x: &hitch_dynamics::MultirotorState| {
            quaternion_ok(&x.body.q_wb)?;
            match x.rotor_speeds.iter().find(|s| **s < -1e-9 || **s > w_max * (1.0 + 1e-9)) {
                Some(s) => Err(format!("rotor speed {s} outside [0, {w_max}]")),
                None => Ok(()),
            }
        });
        let mut sim = Simulation::builder(quad, se3(&p, p.mass), Hover { p: target, yaw: 0.0 })
            .probe(watch)
            .config(short_run())
            .build()
            .unwrap();
        let run = sim.run(x0).unwrap();
        let watch = &sim.probes.1;
        prop_assert!(watch.breach.is_none(), "{:?}", watch.breach);
        ended_finite(&run, watch.steps)?;
    }

    #[test]
    fn tether_keeps_the_vehicle_on_its_link(
        pull in 1.0..6.0f64,
        radius in 0.05..0.3f64,
        inertia in 0.01..0.3f64,
        l in 0.5..4.0f64,
        elevation in 0.3..1.3f64,
        azimuth in -0.6..0.6f64,
        q_dot in v3(0.3),
        at_sea in any::<bool>(),
    ) {
        let p = MultirotorParams { rotor_speed_max: 900.0, ..params::generic_1kg() };
        let tp = TetherParams {
            winch_inertia: inertia,
            winch_radius: radius,
            winch_torque: -pull * radius,
            ..TetherParams::paper()
        };
        let platform: Arc<dyn hitch_core::tether::PlatformMotion> =
            if at_sea { Arc::new(ShipDeck::moderate_sea()) } else { Arc::new(AtRest::default()) };
        let pl = TetheredVehicle::new(Multirotor::new(p.clone()).unwrap(), tp, platform).unwrap();
        let mut x0 = pl.holding_state(Vector3::new(l, elevation, azimuth), 0.0, hitch_core::GRAVITY);
        x0.q_dot = q_dot;
        let start = pl.vehicle(&x0).p_w;
        let watch = Watch::new(|t, pl: &TetheredVehicle, x: &hitch_dynamics::tether::TetherState| {
            quaternion_ok(&x.q_wb)?;
            if x.q.x <= 0.0 {
                return Err(format!("link length {}", x.q.x));
            }
            let d = (pl.vehicle(x).p_w - pl.platform_state(t).p_w[0]).norm();
            if (d - x.q.x).abs() > 1e-9 * x.q.x.max(1.0) {
                return Err(format!("vehicle {d} m from the winch on a link of {} m", x.q.x));
            }
            Ok(())
        });
        let mut sim = Simulation::builder(pl, se3(&p, p.mass), Hover { p: start, yaw: 0.0 })
            .probe(watch)
            .config(short_run())
            .build()
            .unwrap();
        let run = sim.run(x0).unwrap();
        let watch = &sim.probes.1;
        prop_assert!(watch.breach.is_none(), "{:?}", watch.breach);
        ended_finite(&run, watch.steps)?;
        prop_assert!(run.steps > 0);
    }

    #[test]
    fn slung_load_cable_is_never_longer_than_itself(
        load in 0.05..0.5f64,
        cable in 0.2..2.0f64,
        hybrid in any::<bool>(),
        swing in v3(0.6),
        w in v3(2.0),
        v in v3(1.0),
    ) {
        let p = MultirotorParams { rotor_speed_max: 900.0, ..params::generic_1kg() };
        let pl = SlungLoad::new(
            Multirotor::new(p.clone()).unwrap(),
            SlungLoadParams { load_mass: load, cable_length: cable, hybrid },
        )
        .unwrap();
        let target = Vector3::new(0.0, 0.0, 3.0);
        let mut x0 = pl.hanging_state(target);
        // Swing the cable (taut) and set the load moving: the vehicle follows from x_L − l q.
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(swing.x, swing.y, 0.0)) * Vector3::new(0.0, 0.0, -1.0);
        x0.q = S2::new(q).unwrap();
        x0.x_l = target + q * cable;
        x0.w = w - q * q.dot(&w);
        x0.v_l = v;
        let watch = Watch::new(move |_, pl: &SlungLoad, x: &hitch_dynamics::slung_load::SlungState| {
            quaternion_ok(&x.q_wb)?;
            let n = x.q.vec().norm();
            if (n - 1.0).abs() > 1e-9 {
                return Err(format!("|q| = {n}"));
            }
            let d = (pl.vehicle(x).p_w - x.x_l).norm();
            let l = pl.params().cable_length;
            if d > l * (1.0 + 1e-9) {
                return Err(format!("cable spans {d} m, longer than its {l} m"));
            }
            if x.taut && (d - l).abs() > 1e-9 * l {
                return Err(format!("taut cable spans {d} m, not its {l} m"));
            }
            Ok(())
        });
        let mut sim = Simulation::builder(pl, se3(&p, p.mass + load), Hover { p: target, yaw: 0.0 })
            .probe(watch)
            .config(short_run())
            .build()
            .unwrap();
        let run = sim.run(x0).unwrap();
        let watch = &sim.probes.1;
        prop_assert!(watch.breach.is_none(), "{:?}", watch.breach);
        ended_finite(&run, watch.steps)?;
    }

    #[test]
    fn contact_tool_wrench_stays_in_its_limits(
        stiffness in 0.5..2.0f64,
        mu in 0.2..1.0f64,
        gap in 0.005..0.05f64,
        push in 0.02..0.08f64,
        approach in 0.05..0.5f64,
        side in -0.3..0.3f64,
        yaw in -0.3..0.3f64,
    ) {
        let p = hitch_validation::contact::vehicle();
        let mut tool = ToolParams::mohammadi2021();
        tool.stiffness *= stiffness;
        tool.friction = hitch_core::contact::FrictionLimits::uniform_disk(mu, tool.friction.disk_radius);
        let hover = Vector3::new(0.0, 0.0, 2.0);
        let tip = hover + UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * tool.d;
        // A wall (0.1 m thick) whose face is `gap` ahead of the tool's tip, facing −x.
        let wall = Surface {
            half_extents: Vector3::new(0.05, 2.0, 2.0),
            pose: Isometry3::translation(tip.x + gap + 0.05, tip.y, tip.z),
            on_cart: false,
        };
        let pl = ContactTool::new(
            Multirotor::new(p.clone()).unwrap(),
            ContactToolParams { tool, surfaces: vec![wall], cart: None },
        )
        .unwrap();
        let mut x0 = pl.hover_state(hover, yaw);
        x0.vehicle.body.v_w = Vector3::new(approach, side, 0.0);
        // Aim past the face so the controller presses the tool on the wall.
        let target = hover + Vector3::new(gap + push, 0.0, 0.0);
        let f = tool.friction;
        let watch = Watch::new(move |_, pl: &ContactTool, x: &hitch_dynamics::contact_tool::ContactToolState| {
            quaternion_ok(&x.vehicle.body.q_wb)?;
            let w = pl.tool_wrench(x);
            let (fc, tc) = (w.force_c, w.torque_c);
            let fn_ = fc.z;
            let tol = 1e-9 * (1.0 + fn_.abs());
            if !w.touching {
                return if fc.norm() == 0.0 && tc.norm() == 0.0 {
                    Ok(())
                } else {
                    Err(format!("a wrench {fc:?}, {tc:?} out of contact"))
                };
            }
            if fn_ < -tol {
                return Err(format!("a pulling normal force {fn_}"));
            }
            if fc.xy().norm() > f.mu_s * fn_ + tol {
                return Err(format!("friction {} beyond μ f_n = {}", fc.xy().norm(), f.mu_s * fn_));
            }
            if tc.z.abs() > f.mu_t * fn_ + tol {
                return Err(format!("torsion {} beyond μ_t f_n = {}", tc.z.abs(), f.mu_t * fn_));
            }
            if tc.xy().norm() > f.disk_radius * fn_ + tol {
                return Err(format!("tilt torque {} beyond r_d f_n = {}", tc.xy().norm(), f.disk_radius * fn_));
            }
            Ok(())
        });
        let mut sim = Simulation::builder(pl, se3(&p, p.mass), Hover { p: target, yaw })
            .probe(watch)
            .config(SimConfig { duration: 2.0, ..short_run() })
            .build()
            .unwrap();
        let run = sim.run(x0).unwrap();
        let watch = &sim.probes.1;
        prop_assert!(watch.breach.is_none(), "{:?}", watch.breach);
        ended_finite(&run, watch.steps)?;
        // The tool reached the wall: the run has contact events.
        prop_assert!(run.events.iter().any(|(_, e)| e.kind == "tool_contact"), "{:?}", run.events);
    }
}
