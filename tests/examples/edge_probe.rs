//! Probe for the failure-class tests: ramps one joint's target during manipulation (rad/s)
//! and prints one finger's true contact every 100 steps.
//! `cargo run --release -p inhand-tests --example edge_probe -- OBJECT JOINT RATE FINGER`
use inhand_controller::Controller;
use inhand_frames::Phase;
use inhand_model::config::InhandConfig;
use inhand_model::gravity::Gravity;
use inhand_model::hand::HandModel;
use inhand_model::object::ObjectSpec;
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_sim_rapier::Simulation;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let object = ObjectSpec::resolve(&args[1]).unwrap();
    let joint: usize = args[2].parse().unwrap();
    let rate: f64 = args[3].parse().unwrap();
    let finger: usize = args[4].parse().unwrap();
    let task = Task::TranslateY;
    let config = InhandConfig::default();
    let mut sim = Simulation::new(&Scenario::new(&object, task, &config.timing, Gravity::Axis).unwrap(), 1).unwrap();
    let mut ctl = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    let mut start: Option<(u64, f64)> = None;
    while sim.phase() != Phase::Done {
        let (state, truth) = sim.observe();
        let mut cmd = ctl.step(&state);
        if sim.phase() == Phase::Manipulate {
            let (t0, q0) = *start.get_or_insert((sim.seq(), cmd.target_joint_angles_rad[joint]));
            let t = (sim.seq() - t0) as f64 * config.timing.step_s;
            cmd.target_joint_angles_rad[joint] = (q0 + rate * t).clamp(-0.262, 1.571);
        }
        if sim.seq().is_multiple_of(100) {
            let c = truth.contacts[finger];
            let p = truth.object_pose_world.position_m;
            let n = c.normal_object;
            let q = state.joint_angles_rad[joint];
            println!(
                "{} phase {} touching {} f {:.2} n_obj [{:+.2} {:+.2} {:+.2}] object [{:+.4} {:+.4} {:+.4}] q {q:.3}",
                sim.seq(),
                truth.header.phase,
                c.in_contact,
                c.force_n,
                n[0],
                n[1],
                n[2],
                p[0],
                p[1],
                p[2]
            );
        }
        sim.advance(&cmd);
    }
}
