// A controller that needs the line force, flown on a plant that has no line: `build` must not
// compile, and the error must name the controller, the signal and the plant.
use hitch_control::prelude::*;
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::Simulation;
use hitch_signal_tests::{Hold, LineForceFeedforward};
use nalgebra::Vector3;

fn main() {
    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*quad.layout(), 0.0, p.max_rotor_thrust()).unwrap();
    let ff = LineForceFeedforward::new(Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc), 1.0);
    let _sim = Simulation::builder(quad, ff, Hold { p: Vector3::zeros(), yaw: 0.0 }).build();
}
