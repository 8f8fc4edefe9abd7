//! The protocol's contract, machine-readable for processes in other languages: `inhand
//! contract --json` prints it, and the Python bridge's tests check every name and number the
//! bridge uses against it, so that a rename on either side fails a test. All of it comes from
//! the Rust definitions the components use.

use crate::exit::ExitKind;
use crate::layout::{ProtocolLayout, protocol_layout};
use crate::transport;
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::RejectCounts;
use inhand_frames::{
    COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD, COMMAND_FLAG_NO_POSITIVE_FORCES, FINGERS, Phase, STATE_FLAG_POSE_INVALID,
    state_flag_tip_invalid,
};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Serialize)]
pub struct Contract {
    pub frame_version: u32,
    /// The episode log's format version (its magic and layout: `log.rs`).
    pub log_version: u32,
    pub iceoryx2_version: &'static str,
    /// Every frame type's layout (as `inhand layout --json`).
    pub layout: ProtocolLayout,
    /// The iceoryx2 config prefix of a user's runs (`{uid}`: the effective user id).
    pub domain_prefix: &'static str,
    /// The iceoryx2 root path of a user's runs.
    pub root_path: &'static str,
    /// How names are made: `{run_id}`, `{topic}` and `{component}` are placeholders.
    pub service_name: String,
    pub node_name: String,
    pub wake_topic: String,
    /// Every stream's topic.
    pub topics: Vec<&'static str>,
    /// The run's graph: every stream's frame, producer, consumers and when each is woken.
    pub streams: Vec<crate::topology::StreamContract>,
    /// The wake-ups that carry no frame.
    pub doorbells: Vec<crate::topology::DoorbellContract>,
    /// The attributes every publish-subscribe service is opened with.
    pub service: ServiceAttributes,
    pub dead_peer_check_ms: u128,
    /// Lockstep: the simulator wakes the recorder every `recorder_batch` cycles and runs at most
    /// `recorder_lag` cycles ahead of its acknowledgement.
    pub recorder_batch: u64,
    pub recorder_lag: u64,
    /// The environment variable in which the launcher names the core of a component's loop.
    pub core_env: &'static str,
    /// The largest event id of every wake-up event (frames notify with 0, ticks with 1).
    pub event_id_max_value: usize,
    /// Phase name → the header's raw value.
    pub phases: BTreeMap<&'static str, u32>,
    /// Command header flag name → bit.
    pub command_flags: BTreeMap<&'static str, u32>,
    /// Sensed-state header flag name → bit: the validity bits (set = invalid).
    pub state_flags: BTreeMap<&'static str, u32>,
    pub components: Vec<ComponentContract>,
    pub engines: Vec<&'static str>,
    /// The keys of a rejection count, in the order of the report frame's fields.
    pub rejection_keys: [&'static str; 5],
    /// Exit status name → code.
    pub exit_codes: BTreeMap<&'static str, u8>,
    /// Every option of a component's command line.
    pub run_options: Vec<OptionContract>,
    /// `--controller python:MODULE:CLASS`: the prefix, and how messages name the process
    /// (`{module}` and `{class}` are placeholders).
    pub python_controller_prefix: &'static str,
    pub python_controller_name: String,
    /// `--controller` of a run whose controller joins it by itself (the Gymnasium environment).
    pub external_controller: String,
}

#[derive(Debug, Serialize)]
pub struct ServiceAttributes {
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub subscriber_buffer: usize,
    pub history_size: usize,
}

#[derive(Debug, Serialize)]
pub struct ComponentContract {
    pub name: &'static str,
    /// Process name by engine (only the simulator's differs).
    pub process: BTreeMap<&'static str, &'static str>,
    /// The stream its rejection counts go to the recorder on, if any.
    pub rejections_topic: Option<&'static str>,
}

#[derive(Debug, Serialize)]
pub struct OptionContract {
    /// `--name`.
    pub flag: String,
    /// Whether it takes a value (else it is a switch).
    pub takes_value: bool,
    pub default: Option<String>,
    /// The values it accepts, when they are a fixed set.
    pub choices: Vec<String>,
}

/// Every option of [`crate::run::RunOptions`], from its clap definition.
fn run_options() -> Vec<OptionContract> {
    use clap::{Args, Command};
    let command = crate::run::RunOptions::augment_args(Command::new("component"));
    command
        .get_arguments()
        .filter_map(|arg| {
            let long = arg.get_long()?;
            Some(OptionContract {
                flag: format!("--{long}"),
                takes_value: arg.get_action().takes_values(),
                default: arg.get_default_values().first().map(|v| v.to_string_lossy().into_owned()),
                choices: arg.get_possible_values().iter().map(|v| v.get_name().to_string()).collect(),
            })
        })
        .collect()
}

pub fn contract() -> Contract {
    let phases = [Phase::Grasp, Phase::Stabilise, Phase::Manipulate, Phase::Done];
    Contract {
        frame_version: inhand_frames::FRAME_VERSION,
        log_version: crate::log::LOG_VERSION,
        iceoryx2_version: inhand_frames::ICEORYX2_VERSION,
        layout: protocol_layout(),
        domain_prefix: transport::PREFIX_PATTERN,
        root_path: transport::ROOT_PATH_PATTERN,
        service_name: transport::service_name("{run_id}", "{topic}"),
        node_name: transport::node_name_of("{component}", "{run_id}"),
        wake_topic: transport::wake_topic_of("{component}"),
        topics: crate::topology::topics(),
        streams: crate::topology::streams_contract(),
        doorbells: crate::topology::doorbells_contract(),
        service: ServiceAttributes {
            max_publishers: transport::MAX_PUBLISHERS,
            max_subscribers: transport::MAX_SUBSCRIBERS,
            subscriber_buffer: transport::SUBSCRIBER_BUFFER,
            history_size: transport::HISTORY_SIZE,
        },
        dead_peer_check_ms: crate::stage::DEAD_PEER_CHECK.as_millis(),
        recorder_batch: transport::RECORDER_BATCH,
        recorder_lag: transport::RECORDER_LAG,
        core_env: crate::placement::CORE_ENV,
        event_id_max_value: transport::EVENT_ID_MAX_VALUE,
        phases: phases.into_iter().map(|p| (p.name(), p as u32)).collect(),
        command_flags: [
            ("no_positive_forces", COMMAND_FLAG_NO_POSITIVE_FORCES),
            ("clamped", COMMAND_FLAG_CLAMPED),
            ("held", COMMAND_FLAG_HELD),
        ]
        .into(),
        state_flags: ["thumb_invalid", "first_invalid", "middle_invalid", "ring_invalid"]
            .into_iter()
            .zip((0..FINGERS).map(state_flag_tip_invalid))
            .chain([("pose_invalid", STATE_FLAG_POSE_INVALID)])
            .collect(),
        components: Component::ALL
            .into_iter()
            .map(|c| ComponentContract {
                name: c.name(),
                process: Engine::ALL.into_iter().map(|e| (e.name(), c.process_name(e))).collect(),
                rejections_topic: crate::topology::rejections_topic(c),
            })
            .collect(),
        engines: Engine::ALL.into_iter().map(Engine::name).collect(),
        rejection_keys: RejectCounts::KEYS,
        exit_codes: ExitKind::ALL.into_iter().map(|k| (k.name(), k.code())).collect(),
        run_options: run_options(),
        python_controller_prefix: crate::controller_choice::PYTHON_PREFIX,
        python_controller_name: crate::ControllerChoice::Python { module: "{module}".into(), class: "{class}".into() }
            .process_name(),
        external_controller: crate::ControllerChoice::External.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_option_is_listed_with_its_default() {
        let options = contract().run_options;
        let find = |flag: &str| options.iter().find(|o| o.flag == flag).unwrap_or_else(|| panic!("{flag} missing"));
        assert_eq!(find("--object").default.as_deref(), Some("cylinder"));
        assert!(!find("--realtime").takes_value);
        assert_eq!(find("--sim").choices, ["rapier", "pybullet", "mujoco", "mujoco-py"]);
        assert!(find("--run-id").takes_value && find("--run-id").default.is_none());
        assert!(find("--inject-fault").choices.contains(&"out-of-range-command".to_string()));
    }

    #[test]
    fn rejection_keys_are_the_counts_json_fields() {
        let json = serde_json::to_value(RejectCounts::default()).expect("serialises");
        let keys: Vec<&str> = json.as_object().expect("object").keys().map(String::as_str).collect();
        let mut expected = RejectCounts::KEYS.to_vec();
        expected.sort();
        let mut keys = keys;
        keys.sort();
        assert_eq!(keys, expected);
    }
}
