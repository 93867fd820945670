// The plant provides the line force the controller needs, but no sensor was added for it with
// `.aux(...)`: the error must say which signal has no sensor and how to add one.
use hitch_control::prelude::*;
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::Simulation;
use hitch_signal_tests::{ElasticLineQuad, Hold, LineForceFeedforward};
use nalgebra::Vector3;

fn main() {
    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*quad.layout(), 0.0, p.max_rotor_thrust()).unwrap();
    let plant = ElasticLineQuad { quad, anchor: Vector3::zeros(), k: 20.0, l0: 1.0 };
    let ff = LineForceFeedforward::new(Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc), 1.0);
    let _sim = Simulation::builder(plant, ff, Hold { p: Vector3::zeros(), yaw: 0.0 }).build();
}
