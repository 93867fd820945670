// A load controller needs the load's position and the cable's direction (`LoadSignal`): on the
// tethered vehicle, which carries no load, `build` must not compile, and the error must name the
// controller, the signal and the plant. (The controller is taken as an argument: a
// compile-fail test never runs, so it need not be built.)
use hitch_control::load_backstepping::LoadBackstepping;
use hitch_control::prelude::*;
use hitch_core::Trajectory;
use hitch_core::slung::LoadReference;
use hitch_dynamics::tether::TetheredVehicle;
use hitch_sim::harness::Simulation;

fn fly(
    plant: TetheredVehicle,
    stack: Then<Then<LoadBackstepping, RateController>, Allocator>,
    reference: impl Trajectory<Output = LoadReference>,
) {
    let _sim = Simulation::builder(plant, stack, reference).build();
}

fn main() {}
