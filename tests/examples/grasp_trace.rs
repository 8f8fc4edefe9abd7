//! Traces the grasp and stabilise phases of a cylinder episode every 20 steps: per fingertip
//! the contact force and the gap between fingertip sphere and cylinder (ground truth).
use inhand_controller::Controller;
use inhand_model::config::InhandConfig;
use inhand_model::gravity::Gravity;
use inhand_model::hand::{HandModel, palm_in_world};
use inhand_model::object::ObjectSpec;
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_sim_rapier::Simulation;
fn main() {
    let object = ObjectSpec::resolve("cylinder").unwrap();
    let config = match std::env::args().nth(1) {
        Some(p) => InhandConfig::from_toml_file(std::path::Path::new(&p)).unwrap(),
        None => InhandConfig::default(),
    };
    let hand = HandModel::shadow();
    let mut sim =
        Simulation::new(&Scenario::new(&object, Task::TranslateY, &config.timing, Gravity::Axis).unwrap(), 1).unwrap();
    let mut ctl = Controller::new(hand.clone(), config.controller.clone(), config.timing.clone(), Task::TranslateY);
    while sim.seq() < 1400 {
        let (state, truth) = sim.observe();
        let cmd = ctl.step(&state);
        if sim.seq().is_multiple_of(20) && sim.seq() >= 200 {
            let obj = truth.object_pose_world.to_isometry();
            let mut line = format!("{:5} ph{} ", sim.seq(), state.header.phase);
            for (i, chain) in hand.chains.iter().enumerate() {
                let tip_world = palm_in_world() * chain.tip_centre(&state.joint_angles_rad);
                let local = obj.inverse() * tip_world;
                let gap = (local.x * local.x + local.y * local.y).sqrt() - 0.014 - 0.010;
                let c = &state.fingertips[i];
                line += &format!(
                    "| {}{:4.2}N gap{:+5.1}mm plan{:4.2} ",
                    if c.in_contact != 0 { "+" } else { " " },
                    c.force_n,
                    gap * 1e3,
                    cmd.planned_force_n[i]
                );
            }
            line += &format!(
                "| coll {:x} nontip {:x} obj_y {:+.2}mm",
                truth.finger_collisions,
                truth.non_tip_object_contacts,
                obj.translation.y * 1e3
            );
            println!("{line}");
            if truth.finger_collisions != 0 {
                println!("      colliding {:?}", sim.scene().touching_link_pairs());
            }
            if std::env::var("RAW").is_ok() {
                for f in inhand_model::hand::Finger::ALL {
                    println!("      {f:?} raw {:?}", sim.scene().raw_tip_contacts(f));
                }
            }
        }
        sim.advance(&cmd);
    }
}
