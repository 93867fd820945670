// The tether controller needs the link coordinates and the platform feed: flown on the plain
// multirotor, which has neither, `build` must not compile, and the error must name the
// controller, the signals and the plant.
use hitch_control::tether_dfl::{TetherDfl, TetherGains};
use hitch_core::Trajectory;
use hitch_core::tether::{TetherModel, TetherReference};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::Simulation;
use nalgebra::Vector3;

struct HoldLink;

impl Trajectory for HoldLink {
    type Output = TetherReference;
    fn eval(&self, _t: f64) -> TetherReference {
        TetherReference::hold(Vector3::new(2.0, 1.0, 0.0), 0.0)
    }
    fn duration(&self) -> f64 {
        1.0
    }
}

fn main() {
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    let dfl = TetherDfl::new(TetherModel::paper(), TetherGains::paper()).unwrap();
    let _sim = Simulation::builder(quad, dfl, HoldLink).build();
}
