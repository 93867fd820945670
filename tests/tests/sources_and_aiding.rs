//! A reference source that replans from the estimate, and an estimator fed by two aiding
//! sensors at different rates and latencies with NEES per step.

use hitch_control::prelude::*;
use hitch_core::{FlatReference, Plant, RigidBodyState, Trajectory};
use hitch_dynamics::{Multirotor, params};
use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
use hitch_sim::SimError;
use hitch_sim::feedback::{Aided, Scheduled};
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::probe::{NeesProbe, Probe, ProbeContext, ProbeLog};
use hitch_sim::reference::{ReferenceContext, ReferenceSource};
use hitch_sim::rng::SimRng;
use hitch_sim::sensors::{Gnss, Imu, ImuParams, Mocap, MocapParams};
use hitch_trajectory::{EndCondition, PiecewisePolynomial, WaypointProblem};
use nalgebra::Vector3;

/// `(time, plan start, estimate, truth)` of one replan.
type Replan = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// The feedback of these tests: IMU, mocap and GNSS into the IMU + mocap filter.
type Feedback = Aided<
    MocapImuFilter,
    (Scheduled<Mocap, hitch_core::MocapSample>, Scheduled<Gnss, hitch_core::GnssSample>),
>;

/// Every `period` seconds until 1 s before the arrival time `transit`, a new minimum-snap
/// segment from where the controller *thinks* the vehicle is (estimated position and velocity)
/// to rest at the goal at `transit`: a receding-horizon planner fed by the estimate.
struct ReplanFromEstimate {
    goal: Vector3<f64>,
    period: f64,
    transit: f64,
    plan: Option<PiecewisePolynomial>,
    next: f64,
    /// (time, plan start, estimate, truth) at every replan.
    log: Vec<Replan>,
}

impl<P: Plant> ReferenceSource<P> for ReplanFromEstimate {
    type Output = FlatReference;
    fn reference(&mut self, c: &ReferenceContext<'_, P>, _rng: &mut SimRng) -> FlatReference {
        if self.plan.is_none() || (c.t >= self.next - 1e-12 && c.t <= self.transit - 1.0) {
            let from = c.estimate.p_w;
            let problem = WaypointProblem {
                waypoints: vec![from, self.goal],
                durations: vec![self.transit - c.t],
                order: 4,
                start: EndCondition::Fixed(vec![c.estimate.v_w]),
                end: EndCondition::Rest,
                t0: c.t,
            };
            self.plan = Some(problem.solve().expect("a two-point plan").trajectory);
            self.next = c.t + self.period;
            self.log.push((c.t, from, c.estimate.p_w, c.plant.vehicle(c.x).p_w));
        }
        self.plan.as_ref().expect("planned").eval(c.t)
    }
}

fn filter_feedback(x0: &RigidBodyState) -> Feedback {
    let imu_params =
        ImuParams { gyro_bias_random_walk: 0.0, accel_bias_random_walk: 0.0, ..ImuParams::consumer_mems() };
    let imu = Imu::new(imu_params).unwrap();
    let mocap =
        Mocap::new(MocapParams { period: 0.02, position_std: 2e-3, attitude_std: 1e-3, latency: 0.0 })
            .unwrap();
    let gnss = Gnss {
        horizontal_std: 0.02,
        vertical_std: 0.02,
        velocity_std: None,
        report_accuracy: false,
        ..Gnss::rtk()
    };
    // Mocap at 50 Hz arriving 20 ms late, RTK-GNSS at 10 Hz arriving 100 ms late, 10 % lost.
    let aiding = (
        Scheduled::new(mocap, "mocap", 0.02, 0.02, 0.0).unwrap(),
        Scheduled::new(gnss, "gnss", 0.1, 0.1, 0.1).unwrap(),
    );
    let params = MocapImuParams {
        mocap_position_std: 2e-3,
        gnss_position_std: 0.02,
        mocap_attitude_std: 1e-3,
        ..MocapImuParams::default()
    };
    Aided::new(MocapImuFilter::with_initial(params, x0), imu, aiding)
}

fn stack()
-> impl hitch_core::Controller<Reference = FlatReference, Aux = (), Output = hitch_core::RotorThrusts> {
    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc)
}

#[test]
fn a_reference_source_replans_from_the_estimate_and_reaches_the_goal() {
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    let start = Vector3::new(0.0, 0.0, 1.0);
    let goal = Vector3::new(2.0, -1.0, 1.5);
    let x0 = quad.hover_state(start);
    let source = ReplanFromEstimate { goal, period: 0.5, transit: 4.0, plan: None, next: 0.0, log: vec![] };
    let mut sim = Simulation::builder(quad, stack(), source)
        .feedback(filter_feedback(&x0.body))
        .config(SimConfig { duration: 8.0, control_period: 0.005, log_period: None, ..SimConfig::default() })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    let log = &sim.reference.log;
    // Stepped at the control rate, it replanned every 0.5 s until 1 s before arrival: t = 0 … 3.
    assert_eq!(log.len(), 7);
    for (t, from, est, truth) in log {
        // Each plan starts exactly at the estimate, which is not the truth.
        assert_eq!(from, est, "plan at t = {t} starts off the estimate");
        assert!(*t == 0.0 || (est - truth).norm() > 0.0);
    }
    let end = out.recorder.positions().last().unwrap();
    assert!((end - goal).norm() < 0.02, "ended {:.3} m from the goal", (end - goal).norm());
    // Each plan starts on the estimated velocity too: the reference is continuous in position
    // and velocity up to the estimate's error at each replan (mm-level on this filter).
    assert!(out.recorder.max_speed() < 1.5, "max speed {}", out.recorder.max_speed());
}

/// Records, at every control update, the NEES the harness's probe sees and an independent
/// recomputation from the truth, the estimate and the covariance.
#[derive(Default)]
struct NeesCheck {
    worst_mismatch: f64,
    n: usize,
}

impl<P: Plant, R, D> Probe<P, R, D> for NeesCheck {
    fn step(&mut self, c: &ProbeContext<'_, P, R, D>, _: Option<&mut ProbeLog<'_>>) -> Result<(), SimError> {
        if let (true, Some(cov)) = (c.control_tick, c.covariance) {
            let truth = c.plant.vehicle(c.x);
            let e = hitch_core::estimate::state_error(&truth, c.estimate);
            let direct = e.dot(&(cov.try_inverse().expect("invertible") * e));
            let via = hitch_core::estimate::nees(&truth, c.estimate, cov).unwrap();
            self.worst_mismatch = self.worst_mismatch.max((direct - via).abs() / direct.max(1e-12));
            self.n += 1;
        }
        Ok(())
    }
}

#[test]
fn an_estimator_with_two_aiding_sensors_at_their_own_rates_and_latencies_reports_nees_per_step() {
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    let target = Vector3::new(0.0, 0.0, 1.0);
    let x0 = quad.hover_state(target);
    let mut sim = Simulation::builder(quad, stack(), hitch_trajectory::Hover { p: target, yaw: 0.0 })
        .feedback(filter_feedback(&x0.body))
        .probe(NeesProbe::default())
        .probe(NeesCheck::default())
        .config(SimConfig {
            duration: 10.0,
            control_period: 0.01,
            log_period: None,
            seed: 5,
            ..SimConfig::default()
        })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    let (mocap, gnss) = (&sim.feedback.aiding.0, &sim.feedback.aiding.1);
    // Mocap: 500 samples, the last one still in flight (20 ms latency): 499 delivered.
    assert_eq!((mocap.delivered, mocap.dropped), (499, 0));
    // GNSS: 100 samples, 10 % dropout, the last in flight.
    assert_eq!(gnss.delivered + gnss.dropped, 99);
    assert!((3..=20).contains(&gnss.dropped), "dropped {}", gnss.dropped);
    // NEES at every control update (1000), equal to e^T P^-1 e recomputed independently.
    let check = &sim.probes.1;
    assert_eq!(check.n, 1000);
    assert!(check.worst_mismatch < 1e-9, "mismatch {}", check.worst_mismatch);
    let m = &out.metrics;
    assert_eq!(m.get("nees_samples"), Some(1000.0));
    let (nees, nees_pos) = (m.get("nees_mean").unwrap(), m.get("nees_pos_mean").unwrap());
    println!("mean NEES {nees:.2} (9 dof), position block {nees_pos:.2} (3 dof)");
    assert!(nees.is_finite() && nees_pos.is_finite());
    // Same seed, same estimate: the run is reproducible bit for bit.
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    let mut again = Simulation::builder(quad, stack(), hitch_trajectory::Hover { p: target, yaw: 0.0 })
        .feedback(filter_feedback(&x0.body))
        .probe(NeesProbe::default())
        .config(SimConfig {
            duration: 10.0,
            control_period: 0.01,
            log_period: None,
            seed: 5,
            ..SimConfig::default()
        })
        .build()
        .unwrap();
    let out2 = again.run(x0).unwrap();
    assert_eq!(out2.metrics.get("nees_mean"), Some(nees));
}

/// The control updates a run announces before its first step ([`Probe::reserve`]) and the ones
/// it makes.
#[derive(Default)]
struct TickCount {
    reserved: Option<usize>,
    ticks: usize,
}

impl<P: Plant, R, D> Probe<P, R, D> for TickCount {
    fn reserve(&mut self, control_ticks: usize) {
        assert!(self.reserved.is_none(), "reserve is called once, before the first step");
        assert_eq!(self.ticks, 0);
        self.reserved = Some(control_ticks);
    }
    fn step(&mut self, c: &ProbeContext<'_, P, R, D>, _: Option<&mut ProbeLog<'_>>) -> Result<(), SimError> {
        self.ticks += usize::from(c.control_tick);
        Ok(())
    }
}

#[test]
fn a_run_reserves_exactly_its_control_updates_before_the_first_step() {
    // 1 kHz physics, control every 10 steps: 100 updates in 1 s; 1.005 s (1005 steps) also
    // updates at step 1000, 101 in all; control at every step of 0.3 s, 300.
    for (duration, control_period, expect) in [(1.0, 0.01, 100), (1.005, 0.01, 101), (0.3, 0.001, 300)] {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let target = Vector3::new(0.0, 0.0, 1.0);
        let x0 = quad.hover_state(target);
        let mut sim = Simulation::builder(quad, stack(), hitch_trajectory::Hover { p: target, yaw: 0.0 })
            .probe(TickCount::default())
            .config(SimConfig { duration, control_period, log_period: None, ..SimConfig::default() })
            .build()
            .unwrap();
        let out = sim.run(x0).unwrap();
        assert_eq!(out.termination, hitch_sim::Termination::Completed);
        let p = &sim.probes.1;
        assert_eq!((p.reserved, p.ticks), (Some(expect), expect), "{duration} s every {control_period} s");
        assert_eq!(out.recorder.len(), expect);
    }
}
