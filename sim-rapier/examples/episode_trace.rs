//! Prints an in-process episode every 100 steps: object vs reference, contacts, planned forces
//! and ground-truth collisions. `cargo run --release -p inhand-sim-rapier --example episode_trace -- cylinder translate-y`
use inhand_controller::Controller;
use inhand_shared::config::InhandConfig;
use inhand_shared::gravity::Gravity;
use inhand_shared::hand::{HandModel, palm_in_world};
use inhand_shared::object::ObjectSpec;
use inhand_shared::scenario::Scenario;
use inhand_shared::task::Task;
use inhand_sim_rapier::Simulation;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let object = ObjectSpec::resolve(args.get(1).map(|s| s.as_str()).unwrap_or("cylinder")).unwrap();
    let task = Task::from_name(args.get(2).map(|s| s.as_str()).unwrap_or("translate-y")).unwrap();
    let config = InhandConfig::default();
    let mut sim = Simulation::new(&Scenario::new(&object, task, &config.timing, Gravity::Axis).unwrap(), 1).unwrap();
    let mut ctl = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    let t0 = std::time::Instant::now();
    let n = sim.total_steps();
    while sim.seq() < n {
        let (state, truth) = sim.observe();
        let cmd = ctl.step(&state);
        if sim.seq().is_multiple_of(100) {
            let p = truth.object_pose_world.position_m;
            let r = (palm_in_world() * cmd.reference_pose_palm.to_isometry()).translation.vector;
            let f: Vec<String> = state
                .fingertips
                .iter()
                .map(|c| format!("{}{:.2}", if c.in_contact != 0 { "+" } else { "-" }, c.force_n))
                .collect();
            println!(
                "{:5} {:?} obj [{:+.4} {:+.4} {:+.4}] ref [{:+.4} {:+.4} {:+.4}] f {:?} plan {:?} coll {} nontip {}",
                sim.seq(),
                state.header.phase,
                p[0],
                p[1],
                p[2],
                r.x,
                r.y,
                r.z,
                f,
                cmd.planned_force_n.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>(),
                truth.finger_collisions,
                truth.non_tip_object_contacts
            );
        }
        sim.advance(&cmd);
    }
    println!("wall {:?} for {} steps", t0.elapsed(), n);
}
