//! Property tests: the config and object-file parsers and the frame validator take any input
//! without a panic; what the parsers refuse gets a one-line error naming the file, and what
//! any of them accepts is within every range the validation promises.

use inhand_model::config::InhandConfig;
use inhand_model::object::ObjectSpec;
use proptest::prelude::*;

/// TOML values of every kind a user might write, sane and not.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1.0e3..1.0e3f64).prop_map(|v| format!("{v}")),
        (0.0..0.2f64).prop_map(|v| format!("{v}")),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        "[a-z ]{0,8}".prop_map(|s| format!("{s:?}")),
        proptest::collection::vec(-1.0..1.0f64, 0..5).prop_map(|v| format!("{v:?}")),
        Just("true".to_string()),
        Just("{ x = 1 }".to_string()),
    ]
}

const CONFIG_KEYS: [&str; 12] = [
    "kp_position",
    "k_stiff_m_per_n",
    "kp_force",
    "ki_force_per_s",
    "grip_force_n",
    "opposition_blend",
    "contact_filter_s",
    "step_s",
    "grasp_s",
    "motion_s",
    "hold_s",
    "unknown_key",
];

const OBJECT_KEYS: [&str; 7] = ["shape", "radius_m", "height_m", "size_m", "mass_kg", "friction", "colour"];

fn one_line_naming(error: &str, file: &str) {
    assert!(!error.contains('\n'), "{error}");
    assert!(error.contains(file), "{error}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_text_is_a_config_or_a_one_line_error(text in "\\PC{0,200}") {
        match InhandConfig::from_toml_str(&text, "fuzz.toml") {
            Ok(config) => prop_assert!(config.validate().is_ok()),
            Err(e) => one_line_naming(&e.to_string(), "fuzz.toml"),
        }
    }

    #[test]
    fn any_config_table_is_valid_or_refused(
        entries in proptest::collection::vec((0..CONFIG_KEYS.len(), value(), any::<bool>()), 0..8)
    ) {
        let mut text = String::new();
        for (key, value, timing) in &entries {
            text += &format!("[{}]\n{} = {value}\n", if *timing { "timing" } else { "controller" }, CONFIG_KEYS[*key]);
        }
        match InhandConfig::from_toml_str(&text, "tables.toml") {
            Ok(config) => prop_assert!(config.validate().is_ok(), "{text}"),
            Err(e) => one_line_naming(&e.to_string(), "tables.toml"),
        }
    }

    #[test]
    fn any_text_is_an_object_or_a_one_line_error(text in "\\PC{0,200}") {
        if let Err(e) = ObjectSpec::from_toml_str(&text, "fuzz-object.toml") {
            one_line_naming(&e.to_string(), "fuzz-object.toml");
        }
    }

    #[test]
    fn any_object_file_is_holdable_or_refused(
        shape in prop_oneof![Just("sphere"), Just("cylinder"), Just("box"), Just("capsule"), Just("torus")],
        entries in proptest::collection::vec((1..OBJECT_KEYS.len(), value()), 0..7)
    ) {
        let mut text = format!("shape = {shape:?}\n");
        let mut seen = std::collections::HashSet::new();
        for (key, value) in &entries {
            if seen.insert(*key) {
                text += &format!("{} = {value}\n", OBJECT_KEYS[*key]);
            }
        }
        match ObjectSpec::from_toml_str(&text, "object.toml") {
            Ok(spec) => {
                prop_assert!(spec.validate().is_ok(), "{text}");
                prop_assert!(spec.half_width_y_m().is_finite() && spec.half_width_y_m() > 0.0, "{text}");
            }
            Err(e) => one_line_naming(&e.to_string(), "object.toml"),
        }
    }
}

mod frames {
    //! The frame validator takes any frame content without a panic and accepts only frames
    //! whose every value is finite and in range.
    use inhand_frames::validate::{check_command, check_state};
    use inhand_frames::{FingertipContact, FrameHeader, JOINTS, JointCommand, Pose, SimState};
    use inhand_model::hand::HandModel;
    use proptest::prelude::*;

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![any::<f64>(), -2.0..2.0f64, Just(f64::NAN), Just(0.0)]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        #[test]
        fn any_state_is_accepted_only_when_sane(
            q in proptest::array::uniform17(any_f64()),
            tip in proptest::array::uniform4((any_f64(), any_f64(), 0u32..3)),
            quaternion in proptest::array::uniform4(any_f64()),
            phase in 0u32..6,
        ) {
            let fingertips = tip.map(|(x, f, c)| FingertipContact { location_palm_m: [x, x, x], force_n: f, in_contact: c, _reserved: 0 });
            let state = SimState {
                header: FrameHeader { phase, ..FrameHeader::ZERO },
                joint_angles_rad: q,
                fingertips,
                object_pose_palm: Pose { position_m: [0.0; 3], orientation_xyzw: quaternion },
                tactile_time_ns: 0,
                pose_time_ns: 0,
            };
            if check_state(&state).is_ok() {
                prop_assert!(q.iter().all(|v| v.is_finite()));
                prop_assert!(fingertips.iter().all(|t| t.force_n.is_finite() && t.force_n >= 0.0 && t.in_contact <= 1));
                prop_assert!((1..=4).contains(&phase));
            }
        }

        #[test]
        fn any_command_is_accepted_only_within_the_joint_limits(targets in proptest::array::uniform17(any_f64())) {
            let limits = HandModel::shadow().joint_limits();
            let command = JointCommand {
                header: FrameHeader::ZERO,
                target_joint_angles_rad: targets,
                reference_pose_palm: Pose::IDENTITY,
                planned_force_n: [1.0; 4],
            };
            if check_command(&command, &limits).is_ok() {
                for k in 0..JOINTS {
                    prop_assert!(targets[k] >= limits[k].0 - 1e-9 && targets[k] <= limits[k].1 + 1e-9);
                }
            }
        }
    }
}
