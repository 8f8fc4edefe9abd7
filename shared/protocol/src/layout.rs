//! Machine-readable layouts of the frames, printed by `inhand layout --json`.
//!
//! The Python bridge checks its `ctypes` mirrors against this description; a test here checks
//! the description against the compiler (every byte of every frame covered by a listed field).

use iceoryx2::prelude::ZeroCopySend;
use inhand_frames::{
    FingertipContact, FrameHeader, GroundTruth, JointCommand, Pose, RejectionReport, SimState, TrueContact,
};
use serde::Serialize;

/// One field of a frame.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct FieldLayout {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    /// Rust spelling: `u64`, `[f64; 17]`, `Pose`, `[FingertipContact; 4]`.
    #[serde(rename = "type")]
    pub type_name: String,
}

/// One `#[repr(C)]` type exchanged between processes.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct TypeLayout {
    pub name: &'static str,
    /// The iceoryx2 type name peers must agree on.
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    /// True for the frames sent on a service on their own (as opposed to nested parts).
    pub is_frame: bool,
    pub fields: Vec<FieldLayout>,
}

/// The whole protocol description.
#[derive(Debug, Clone, Serialize)]
pub struct ProtocolLayout {
    pub frame_version: u32,
    pub iceoryx2_version: &'static str,
    pub types: Vec<TypeLayout>,
}

fn short_type_name<F>(_: *const F) -> String {
    // `core::any::type_name` gives full paths; peers only need the last segments.
    let full = core::any::type_name::<F>();
    let mut out = String::new();
    let mut word = String::new();
    for c in full.chars() {
        if c.is_alphanumeric() || c == '_' {
            word.push(c);
        } else if c == ':' {
            word.clear();
        } else {
            out.push_str(&word);
            word.clear();
            out.push(c);
        }
    }
    out.push_str(&word);
    out
}

macro_rules! type_layout {
    ($ty:ident, is_frame: $is_frame:expr, [$($field:ident),* $(,)?]) => {{
        let probe = core::mem::MaybeUninit::<$ty>::uninit();
        // Only field addresses and types are taken; no value is read.
        let base = probe.as_ptr();
        TypeLayout {
            name: stringify!($ty),
            // SAFETY: `type_name` only returns the string given to `#[type_name]`.
            type_name: unsafe { <$ty as ZeroCopySend>::type_name() },
            size: core::mem::size_of::<$ty>(),
            align: core::mem::align_of::<$ty>(),
            is_frame: $is_frame,
            fields: vec![$(
                FieldLayout {
                    name: stringify!($field),
                    offset: core::mem::offset_of!($ty, $field),
                    // SAFETY: `addr_of!` on a field of an uninitialised value creates no reference.
                    size: size_of_pointee(unsafe { core::ptr::addr_of!((*base).$field) }),
                    type_name: short_type_name(unsafe { core::ptr::addr_of!((*base).$field) }),
                }
            ),*],
        }
    }};
}

fn size_of_pointee<T>(_: *const T) -> usize {
    core::mem::size_of::<T>()
}

/// Every type of the protocol, nested parts first.
pub fn protocol_layout() -> ProtocolLayout {
    ProtocolLayout {
        frame_version: inhand_frames::FRAME_VERSION,
        iceoryx2_version: inhand_frames::ICEORYX2_VERSION,
        types: vec![
            type_layout!(FrameHeader, is_frame: false, [seq, sim_time_ns, send_time_ns, recv_time_ns, run_tag, phase, flags]),
            type_layout!(Pose, is_frame: false, [position_m, orientation_xyzw]),
            type_layout!(FingertipContact, is_frame: false, [location_palm_m, force_n, in_contact, _reserved]),
            type_layout!(TrueContact, is_frame: false, [point_world_m, normal_world, normal_object, force_n, in_contact, _reserved]),
            type_layout!(SimState, is_frame: true, [header, joint_angles_rad, fingertips, object_pose_palm, tactile_time_ns, pose_time_ns]),
            type_layout!(GroundTruth, is_frame: true, [
                header, object_pose_world, object_linear_velocity_m_s, object_angular_velocity_rad_s,
                contacts, finger_collisions, non_tip_object_contacts, object_fixed, late_commands, deadline_misses,
                stale_steps, step_lateness_ns
            ]),
            type_layout!(JointCommand, is_frame: true, [header, target_joint_angles_rad, reference_pose_palm, planned_force_n]),
            type_layout!(RejectionReport, is_frame: true, [header, other_run, repeats, non_finite, out_of_range, gaps]),
        ],
    }
}

#[cfg(test)]
mod tests {
    //! The layout description covers every byte of every frame: no unlisted field, no
    //! implicit padding a foreign mirror could get wrong.
    use super::*;

    /// The blind controller, by construction: nothing its input frame reaches names the
    /// object's shape, size, mass, friction or contact normals.
    #[test]
    fn the_controllers_input_holds_no_object_geometry_mass_friction_or_normals() {
        let layout = protocol_layout();
        let mut pending = vec!["SimState".to_string()];
        let mut seen = Vec::new();
        while let Some(name) = pending.pop() {
            let ty = layout.types.iter().find(|t| t.name == name).unwrap();
            for field in &ty.fields {
                let lowered = field.name.to_lowercase();
                for forbidden in
                    ["normal", "mass", "friction", "radius", "size", "shape", "extent", "inertia", "velocity"]
                {
                    assert!(!lowered.contains(forbidden), "SimState reaches {}.{}", ty.name, field.name);
                }
                let inner = field.type_name.trim_start_matches('[').split(';').next().unwrap().to_string();
                if layout.types.iter().any(|t| t.name == inner) && !seen.contains(&inner) {
                    pending.push(inner.clone());
                    seen.push(inner);
                }
            }
        }
        assert!(seen.contains(&"FingertipContact".to_string()) && seen.contains(&"Pose".to_string()));
    }

    #[test]
    fn fields_tile_each_type_without_gaps() {
        for ty in protocol_layout().types {
            let mut next = 0;
            for field in &ty.fields {
                assert_eq!(field.offset, next, "{}.{} leaves a gap", ty.name, field.name);
                next = field.offset + field.size;
            }
            assert_eq!(next, ty.size, "{} has trailing padding or an unlisted field", ty.name);
        }
    }

    #[test]
    fn type_names_are_versioned_and_unique() {
        let layout = protocol_layout();
        let mut seen = std::collections::HashSet::new();
        for ty in &layout.types {
            assert!(ty.type_name.starts_with("inhand."), "{}", ty.type_name);
            assert!(ty.type_name.ends_with(&format!(".v{}", layout.frame_version)), "{}", ty.type_name);
            assert!(seen.insert(ty.type_name));
        }
    }

    #[test]
    fn field_types_are_spelled_as_in_rust() {
        let layout = protocol_layout();
        let sim = layout.types.iter().find(|t| t.name == "SimState").unwrap();
        let types: Vec<&str> = sim.fields.iter().map(|f| f.type_name.as_str()).collect();
        assert_eq!(types, ["FrameHeader", "[f64; 17]", "[FingertipContact; 4]", "Pose", "u64", "u64"]);
        let header = layout.types.iter().find(|t| t.name == "FrameHeader").unwrap();
        assert_eq!(header.fields[0].type_name, "u64");
        assert_eq!(header.fields[5].type_name, "u32");
    }
}
