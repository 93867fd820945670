//! What is tracked is separate from what the controller is given: a case scores a load's
//! position against a load reference (a reference type of the controller's own, with no vehicle
//! position in it), and `Track(VehiclePosition)` reproduces the harness's own position metrics.

use hitch_control::prelude::*;
use hitch_core::{Controller, Diagnostics, FlatReference, RigidBodyState, S2, Trajectory};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::{LoggableReference, SimConfig, Simulation};
use hitch_sim::tracking::{Track, Tracked, VehiclePosition};
use hitch_tests::{RodQuad, RodState};
use hitch_trajectory::{Hover, SmoothStep};
use nalgebra::Vector3;

/// Where the load should be: position and its first two derivatives, heading of the vehicle.
/// A controller's own reference type; it fixes no vehicle position.
#[derive(Debug, Clone, Copy)]
struct LoadReference {
    p: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
    yaw: f64,
}

impl LoggableReference for LoadReference {
    fn flat(&self) -> Option<FlatReference> {
        None
    }
}

/// A load reference moving the load along a smooth step.
struct LoadStep(SmoothStep);

impl Trajectory for LoadStep {
    type Output = LoadReference;
    fn eval(&self, t: f64) -> LoadReference {
        let f = self.0.eval(t);
        LoadReference { p: f.p, v: f.v, a: f.a, yaw: f.yaw }
    }
    fn duration(&self) -> f64 {
        self.0.duration()
    }
}

/// Quasi-static load controller: keeps the vehicle a rod length above the load reference (the
/// load hanging straight down), flying the vehicle with an inner flat-reference controller whose
/// model mass includes the load.
struct HangAbove<C> {
    inner: C,
    l: f64,
}

impl<C: Controller<Reference = FlatReference, Aux = ()>> Controller for HangAbove<C> {
    type Reference = LoadReference;
    type Aux = ();
    type Output = C::Output;
    fn update(&mut self, t: f64, x: &RigidBodyState, aux: &(), r: &LoadReference) -> C::Output {
        let mut f = FlatReference::hover(r.p + Vector3::new(0.0, 0.0, self.l), r.yaw);
        f.v = r.v;
        f.a = r.a;
        self.inner.update(t, x, aux, &f)
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn diagnostics(&self, d: &mut Diagnostics) {
        self.inner.diagnostics(d);
    }
}

/// The load's position against the load reference.
struct LoadPosition;

impl Tracked<RodQuad, LoadReference> for LoadPosition {
    fn name(&self) -> &str {
        "load_pos"
    }
    fn unit(&self) -> &str {
        "m"
    }
    fn components(&self) -> &[&str] {
        &["x", "y", "z"]
    }
    fn error(&self, _t: f64, plant: &RodQuad, x: &RodState, r: &LoadReference, err: &mut [f64]) -> bool {
        err.copy_from_slice((plant.load(x).0 - r.p).as_slice());
        true
    }
}

fn rod_quad() -> RodQuad {
    let mut p = params::generic_1kg();
    p.drag_quadratic = Vector3::zeros();
    RodQuad { quad: Multirotor::new(p).unwrap(), m_l: 0.2, l: 0.8 }
}

#[test]
fn a_load_reference_is_scored_on_the_load_not_on_the_vehicle() {
    let rq = rod_quad();
    let p = rq.quad.params().clone();
    // The controller's model carries the load's weight, so in equilibrium nothing sags.
    let model = VehicleModel::new(p.mass + rq.m_l, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*rq.quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let inner = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let ctrl = HangAbove { inner, l: rq.l };
    let (from, to) = (Vector3::new(0.0, 0.0, 1.2), Vector3::new(1.0, 0.5, 1.2));
    let step = SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 4.0 };
    let x0: RodState =
        (rq.quad.hover_state(from + Vector3::new(0.0, 0.0, rq.l)), S2::down(), Vector3::zeros());
    let mut sim = Simulation::builder(rq.clone(), ctrl, LoadStep(step))
        .config(SimConfig { duration: 12.0, log_period: None, ..SimConfig::default() })
        .probe(Track::new(LoadPosition).after(8.0))
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    let m = &out.metrics;
    // The reference fixes no vehicle position: the vehicle-position metrics are not reported
    // (rather than as NaN errors and a zero top speed).
    assert!(out.recorder.is_empty());
    for k in ["rms_pos_err_m", "max_speed_mps", "max_accel_mps2"] {
        assert!(m.get(k).is_none(), "{k} = {:?}", m.get(k));
    }
    // The load is: one sample per control update; the move (1.1 m in 4 s) leaves a swing that
    // the vehicle's position loop damps slowly (measured: envelope time constant about 3 s),
    // so the error over the last second is below half of what it was 3 s earlier and the load
    // ends within 1 cm of its target.
    let series = sim.probes.1.series();
    assert_eq!(series.len(), 1200);
    let during = m.get("max_load_pos_err_m").unwrap();
    let (at_8, at_11) = (m.get("max_load_pos_err_after_8s_m").unwrap(), series.max_after(11.0));
    assert!(during > 0.05 && during < 0.3, "max load error during the move {during} m");
    assert!(at_11 < 0.5 * at_8, "swing does not decay: {at_8} m after 8 s, {at_11} m after 11 s");
    assert!(at_11 < 0.01, "load error over the last second {at_11} m");
    let last_x = *sim.probes.1.component(0).unwrap().values().last().unwrap();
    assert!(last_x.abs() < 0.005, "final load x error {last_x} m");
    // The Euclidean norm's RMS equals the root of the components' mean squares summed.
    let parts: f64 =
        ["x", "y", "z"].iter().map(|c| m.get(&format!("rms_load_pos_err_{c}_m")).unwrap().powi(2)).sum();
    assert!((parts.sqrt() - m.get("rms_load_pos_err_m").unwrap()).abs() < 1e-12);
}

#[test]
fn tracking_the_vehicle_position_reproduces_the_harness_metrics() {
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    let p = quad.params().clone();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let x0 = quad.hover_state(Vector3::new(0.4, -0.3, 0.7));
    // Wind pushes the vehicle off, so the error has all three components.
    let d =
        hitch_sim::disturbance::Disturbances { wind_w: Vector3::new(3.0, 1.0, 0.0), ..Default::default() };
    let mut sim = Simulation::builder(quad, stack, Hover { p: Vector3::new(0.0, 0.0, 1.0), yaw: 0.0 })
        .config(SimConfig { duration: 6.0, log_period: None, ..SimConfig::default() })
        .disturbances(d)
        .probe(Track::new(VehiclePosition).after(2.0))
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    let track = &sim.probes.1;
    assert_eq!(track.series().len(), out.recorder.len());
    assert_eq!(track.series().times(), out.recorder.times());
    for (a, b) in track.series().values().iter().zip(out.recorder.errors().values()) {
        assert!((a - b).abs() <= 1e-15 * b.max(1.0), "{a} vs {b}");
    }
    assert_eq!(track.series().rms_after(2.0), out.recorder.rms_after(2.0));
    assert!(out.recorder.rms_after(2.0) > 1e-3, "the wind leaves an error to compare");
    for c in 0..3 {
        assert!(track.component(c).unwrap().rms_after(0.0) > 0.0);
    }
}
