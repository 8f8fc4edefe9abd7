//! Prints the true and sensed contacts of a recorded episode every N steps between two steps:
//! `cargo run --release -p inhand-recorder --example log_contacts -- runs/x/episode.log 500 700 10`
#[path = "common/args.rs"]
mod args;
use args::LogRange;
fn main() {
    let range = LogRange::from_args();
    let log = &range.log;
    for (k, r) in log.records.iter().enumerate().filter(|(k, _)| range.shows(*k)) {
        let truth: Vec<String> = r
            .truth
            .contacts
            .iter()
            .map(|c| format!("{}{:.2}", if c.in_contact != 0 { "+" } else { "-" }, c.force_n))
            .collect();
        let sensed: Vec<String> = r.sensed.fingertips.iter().map(|c| format!("{:.2}", c.force_n)).collect();
        let plan = r.command.map(|c| c.planned_force_n).unwrap_or_default();
        let object_mm = r.truth.object_pose_world.position_m.map(|x| x * 1e3);
        println!(
            "{k:5} phase {} object {object_mm:.1?} mm true {truth:?} sensed {sensed:?} plan {plan:.2?} coll {}",
            r.truth.header.phase, r.truth.finger_collisions
        );
    }
}
