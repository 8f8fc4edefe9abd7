//! Prints, every N steps between two steps, the object's position error (world and object frame), each true
//! contact's point and normal in the object frame, the non-fingertip contacts and the object's velocity:
//! `cargo run --release -p inhand-recorder --example log_detail -- runs/x/episode.log 500 700 1`
#[path = "common/args.rs"]
mod args;
use args::LogRange;
use nalgebra::{Point3, Vector3};
fn main() {
    let range = LogRange::from_args();
    let log = &range.log;
    let limits = inhand_model::hand::HandModel::shadow().joint_limits();
    for (k, r) in log.records.iter().enumerate().filter(|(k, _)| range.shows(*k)) {
        let object = r.truth.object_pose_world.to_isometry();
        let contacts: Vec<String> = r
            .truth
            .contacts
            .iter()
            .map(|c| {
                let p = object.inverse_transform_point(&Point3::from(c.point_world_m)) * 1e3;
                let n = Vector3::from(c.normal_object);
                format!("{:.1},{:.1},{:.1} n{:.2},{:.2},{:.2}", p.x, p.y, p.z, n.x, n.y, n.z)
            })
            .collect();
        let reference = r.command.map(|c| inhand_model::hand::palm_in_world() * c.reference_pose_palm.to_isometry());
        let error = reference.map_or(Vector3::zeros(), |rf| (object.translation.vector - rf.translation.vector) * 1e3);
        let error_object = object.rotation.inverse() * error;
        let v = Vector3::from(r.truth.object_linear_velocity_m_s) * 1e3;
        let w = Vector3::from(r.truth.object_angular_velocity_rad_s);
        let (joint, margin) = (0..limits.len())
            .map(|j| {
                let q = r.state.joint_angles_rad[j];
                (j, (q - limits[j].0).min(limits[j].1 - q))
            })
            .fold((0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a });
        let forces: Vec<String> = r.truth.contacts.iter().map(|c| format!("{:.2}", c.force_n)).collect();
        let plan = r.command.map(|c| c.planned_force_n).unwrap_or_default();
        let plan: Vec<String> = plan.iter().map(|f| format!("{f:.2}")).collect();
        println!(
            "{k:5} err {:.2},{:.2},{:.2} mm (object frame {:.2},{:.2},{:.2}) v {:.0},{:.0},{:.0} mm/s w {:.2},{:.2},{:.2} f {forces:?} limit j{joint} {margin:.3} flags {} nontip {:04b} plan {plan:?} {contacts:?}",
            error.x,
            error.y,
            error.z,
            error_object.x,
            error_object.y,
            error_object.z,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z,
            r.command.map_or(0, |c| c.header.flags),
            r.truth.non_tip_object_contacts
        );
    }
}
