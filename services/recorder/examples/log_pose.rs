//! Prints the object's true pose, the sensed pose (as its sample arrived) and the controller's
//! reference, all in the palm frame (mm), every N steps between two steps; then the sensed
//! pose's mean error over the samples of each phase:
//! `cargo run --release -p inhand-recorder --example log_pose -- runs/x/episode.log 0 3000 100`
#[path = "common/args.rs"]
mod args;
use args::LogRange;
use inhand_model::hand::palm_in_world;
fn main() {
    let range = LogRange::from_args();
    let log = &range.log;
    let palm = palm_in_world().inverse();
    let mm = |v: nalgebra::Vector3<f64>| [v.x * 1e3, v.y * 1e3, v.z * 1e3];
    let mut sums = [(nalgebra::Vector3::zeros(), 0u32); 5];
    let mut last_sample = None;
    for (k, r) in log.records.iter().enumerate().filter(|(k, _)| *k >= range.from && *k < range.to) {
        let truth = palm * r.truth.object_pose_world.to_isometry();
        let sensed = r.sensed.object_pose_palm.to_isometry();
        let phase = r.truth.header.phase as usize;
        if last_sample != Some(r.sensed.pose_time_ns) && r.sensed.pose_valid() {
            last_sample = Some(r.sensed.pose_time_ns);
            // The sample is compared with the truth at the sample's own time.
            let at = log.records.iter().rposition(|s| s.truth.header.sim_time_ns <= r.sensed.pose_time_ns).unwrap_or(k);
            let then = palm * log.records[at].truth.object_pose_world.to_isometry();
            sums[phase.min(4)].0 += sensed.translation.vector - then.translation.vector;
            sums[phase.min(4)].1 += 1;
        }
        if range.shows(k) {
            let reference = r.command.map(|c| c.reference_pose_palm.to_isometry().translation.vector);
            println!(
                "{k:5} phase {phase} true {:.2?} sensed {:.2?} reference {:.2?}",
                mm(truth.translation.vector),
                mm(sensed.translation.vector),
                reference.map(mm)
            );
        }
    }
    for (phase, (sum, n)) in sums.iter().enumerate().filter(|(_, s)| s.1 > 0) {
        println!("phase {phase}: {n} samples, mean sample error {:.3?} mm", mm(sum / *n as f64));
    }
}
