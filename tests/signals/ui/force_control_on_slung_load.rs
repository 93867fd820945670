// The parallel position/force controller needs the contact tool's force and surface
// (`ContactSignal`): on the slung-load plant, which has no tool, `build` must not compile, and
// the error must name the controller, the signal and the plant.
use hitch_control::force_control::ParallelForceControl;
use hitch_control::prelude::*;
use hitch_core::Trajectory;
use hitch_core::contact::MasterCommand;
use hitch_dynamics::slung_load::SlungLoad;
use hitch_sim::harness::Simulation;

fn fly(
    plant: SlungLoad,
    stack: Then<ParallelForceControl, Actuate>,
    master: impl Trajectory<Output = MasterCommand>,
) {
    let _sim = Simulation::builder(plant, stack, master).build();
}

fn main() {}
