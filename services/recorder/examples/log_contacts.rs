//! Prints the true and sensed contacts of a recorded episode every N steps between two steps:
//! `cargo run --release -p inhand-recorder --example log_contacts -- runs/x/episode.log 500 700 10`
use inhand_recorder::read_log;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let log = read_log(std::path::Path::new(&args[1])).unwrap();
    let from: usize = args.get(2).map_or(0, |a| a.parse().unwrap());
    let to: usize = args.get(3).map_or(usize::MAX, |a| a.parse().unwrap());
    let every: usize = args.get(4).map_or(10, |a| a.parse().unwrap());
    for (k, r) in log.records.iter().enumerate().filter(|(k, _)| *k >= from && *k < to && k % every == 0) {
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
