//! `inhand export mcap`: an episode log as an MCAP recording that Foxglove (and any MCAP
//! reader) opens, with Foxglove's published protobuf schemas and timestamps in simulated time.
//!
//! Channels (one message per cycle unless said):
//! - `/tf` (`foxglove.FrameTransforms`): world → palm, every joint's parent link → child link
//!   at the recorded angles, world → `object` (true pose), palm → `object_sensed` (the pose
//!   the controller was given, noise included);
//! - `/scene/hand` (`foxglove.SceneUpdate`, once): the hand's collision shapes, each locked to
//!   its link's frame;
//! - `/scene/object` and `/scene/contacts` (`foxglove.SceneUpdate`): the object's true
//!   primitive, sensed and true contact points, arrows for the sensed force, the planned force
//!   and the true normal;
//! - `/joints`, `/forces`, `/phase` (JSON): joint angles and commanded targets by name,
//!   per-finger forces (sensed, planned, true), the phase;
//! - `/summary` (JSON, once at the end) and the metadata records `episode` and `summary`;
//! - the hand's URDF as an attachment.

pub mod scene;
pub mod video;

pub use inhand_picture::links;

use foxglove::Encode;
use foxglove::schemas::{FrameTransform, FrameTransforms, SceneUpdate};
use inhand_frames::{FINGERS, JointCommand, Phase};
use inhand_model::hand::{HAND_URDF, JOINT_NAMES, palm_in_world};
use inhand_model::object::ObjectSpec;
use inhand_runtime::log::{LogContents, LogRecord, read_log};
use links::LinkTree;
use serde_json::json;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    #[error(transparent)]
    Log(#[from] inhand_runtime::log::LogError),
    #[error("{file}: {message}")]
    Io { file: String, message: String },
    #[error("the hand model: {0}")]
    Hand(String),
    #[error("{0}")]
    Picture(String),
}

/// What an export wrote.
#[derive(Debug, Clone)]
pub struct Written {
    pub path: PathBuf,
    pub messages: u64,
    pub bytes: u64,
}

/// Exports `RUN_DIR/episode.log` (and its `summary.json`, when there) to `out`, default
/// `RUN_DIR/episode.mcap`.
pub fn export_run(run_dir: &Path, out: Option<&Path>) -> Result<Written, ExportError> {
    let log = inhand_runtime::log::log_path(run_dir);
    let contents = read_log(&log)?;
    let summary = std::fs::read_to_string(log.with_file_name("summary.json")).ok();
    let path = out.map_or_else(|| log.with_file_name("episode.mcap"), Path::to_path_buf);
    let messages = export(&contents, summary.as_deref(), &path)?;
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    Ok(Written { path, messages, bytes })
}

struct Recording {
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    channels: BTreeMap<&'static str, u16>,
    messages: u64,
    file: String,
}

impl Recording {
    fn fail(&self, e: impl std::fmt::Display) -> ExportError {
        ExportError::Io { file: self.file.clone(), message: e.to_string() }
    }

    fn add_proto<T: Encode>(&mut self, topic: &'static str) -> Result<(), ExportError> {
        let schema = T::get_schema().expect("Foxglove's schemas have descriptors");
        let id = self.writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(|e| self.fail(e))?;
        let channel = self.writer.add_channel(id, topic, "protobuf", &BTreeMap::new()).map_err(|e| self.fail(e))?;
        self.channels.insert(topic, channel);
        Ok(())
    }

    /// A JSON channel with a JSON schema that names its fields.
    fn add_json(&mut self, topic: &'static str, name: &str, schema: serde_json::Value) -> Result<(), ExportError> {
        let data = serde_json::to_vec(&schema).expect("JSON serialises");
        let id = self.writer.add_schema(name, "jsonschema", &data).map_err(|e| self.fail(e))?;
        let channel = self.writer.add_channel(id, topic, "json", &BTreeMap::new()).map_err(|e| self.fail(e))?;
        self.channels.insert(topic, channel);
        Ok(())
    }

    fn write(&mut self, topic: &'static str, ns: u64, data: &[u8]) -> Result<(), ExportError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.messages as u32,
            log_time: ns,
            publish_time: ns,
        };
        self.writer.write_to_known_channel(&header, data).map_err(|e| self.fail(e))?;
        self.messages += 1;
        Ok(())
    }

    fn write_proto<T: Encode>(&mut self, topic: &'static str, ns: u64, message: &T) -> Result<(), ExportError> {
        let mut buf = Vec::with_capacity(message.encoded_len().unwrap_or(256));
        message.encode(&mut buf).map_err(|e| self.fail(e))?;
        self.write(topic, ns, &buf)
    }

    fn write_json(&mut self, topic: &'static str, ns: u64, value: &serde_json::Value) -> Result<(), ExportError> {
        self.write(topic, ns, &serde_json::to_vec(value).expect("JSON serialises"))
    }
}

fn object_schema(properties: &[(&str, &str)]) -> serde_json::Value {
    let props: serde_json::Map<String, serde_json::Value> =
        properties.iter().map(|(k, t)| (k.to_string(), json!({ "type": t }))).collect();
    json!({ "type": "object", "properties": props })
}

/// Writes the recording; returns the number of messages.
pub fn export(contents: &LogContents, summary: Option<&str>, path: &Path) -> Result<u64, ExportError> {
    let header = &contents.header;
    let object = &header.episode.object;
    let tree = LinkTree::shadow().map_err(ExportError::Hand)?;
    let file = path.display().to_string();
    let io = |e: std::io::Error| ExportError::Io { file: file.clone(), message: e.to_string() };
    let sink = BufWriter::new(std::fs::File::create(path).map_err(io)?);
    let writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Lz4))
        .profile("")
        .library(concat!("inhand ", env!("CARGO_PKG_VERSION")))
        .create(sink)
        .map_err(|e| ExportError::Io { file: file.clone(), message: e.to_string() })?;
    let mut rec = Recording { writer, channels: BTreeMap::new(), messages: 0, file };

    rec.add_proto::<FrameTransforms>("/tf")?;
    for topic in ["/scene/hand", "/scene/object", "/scene/contacts"] {
        rec.add_proto::<SceneUpdate>(topic)?;
    }
    rec.add_json(
        "/joints",
        "inhand.Joints",
        object_schema(&[("seq", "integer"), ("angles_rad", "object"), ("targets_rad", "object")]),
    )?;
    rec.add_json(
        "/forces",
        "inhand.Forces",
        object_schema(&[("sensed_n", "array"), ("planned_n", "array"), ("true_n", "array"), ("in_contact", "array")]),
    )?;
    rec.add_json("/phase", "inhand.Phase", object_schema(&[("seq", "integer"), ("phase", "string")]))?;
    rec.add_json("/summary", "inhand.Summary", json!({ "type": "object" }))?;

    let episode: BTreeMap<String, String> = [
        ("run_id", header.run_id.clone()),
        ("sim", header.sim.clone()),
        ("object", header.object.clone()),
        ("motion", header.motion.clone()),
        ("seed", header.seed.to_string()),
        ("gravity", header.gravity.clone()),
        ("pos_noise_m", header.pos_noise_m.to_string()),
        ("force_noise_n", header.force_noise.to_string()),
        ("object_toml", header.episode.object.to_toml()),
        ("config_toml", header.episode.config.to_toml()),
        ("truncated", contents.truncated.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let metadata = mcap::records::Metadata { name: "episode".into(), metadata: episode };
    rec.writer.write_metadata(&metadata).map_err(|e| rec.fail(e))?;
    let urdf = mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: "shadow_hand_4f.urdf".into(),
        media_type: "application/xml".into(),
        data: std::borrow::Cow::Borrowed(HAND_URDF.as_bytes()),
    };
    rec.writer.attach(&urdf).map_err(|e| rec.fail(e))?;

    let start_ns = contents.records.first().map_or(0, |r| r.truth.header.sim_time_ns);
    let hand = SceneUpdate { deletions: vec![], entities: scene::hand_entities(&tree) };
    rec.write_proto("/scene/hand", start_ns, &hand)?;
    for record in &contents.records {
        write_cycle(&mut rec, &tree, object, record)?;
    }
    let end_ns = contents.records.last().map_or(0, |r| r.truth.header.sim_time_ns);
    if let Some(text) = summary
        && let Ok(value) = serde_json::from_str::<serde_json::Value>(text)
    {
        rec.write_json("/summary", end_ns, &value)?;
        if let Some(map) = value.as_object() {
            let flat = map
                .iter()
                .map(|(k, v)| (k.clone(), v.as_str().map_or_else(|| v.to_string(), str::to_string)))
                .collect();
            let metadata = mcap::records::Metadata { name: "summary".into(), metadata: flat };
            rec.writer.write_metadata(&metadata).map_err(|e| rec.fail(e))?;
        }
    }
    rec.writer.finish().map_err(|e| rec.fail(e))?;
    Ok(rec.messages)
}

fn transform(parent: &str, child: &str, ns: u64, iso: &nalgebra::Isometry3<f64>) -> FrameTransform {
    FrameTransform {
        timestamp: Some(scene::timestamp(ns)),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(scene::vector(&iso.translation.vector)),
        rotation: Some(scene::quaternion(&iso.rotation)),
    }
}

fn write_cycle(
    rec: &mut Recording,
    tree: &LinkTree,
    object: &ObjectSpec,
    record: &LogRecord,
) -> Result<(), ExportError> {
    let ns = record.truth.header.sim_time_ns;
    let q = record.state.joint_angles_rad;
    let mut transforms = vec![transform("world", &tree.root, ns, &palm_in_world())];
    transforms.extend(tree.transforms(&q).into_iter().map(|(parent, child, t)| transform(parent, child, ns, &t)));
    transforms.push(transform("world", "object", ns, &record.truth.object_pose_world.to_isometry()));
    let sensed_pose = record.sensed.object_pose_palm;
    if sensed_pose.position_m.iter().chain(&sensed_pose.orientation_xyzw).all(|v| v.is_finite()) {
        transforms.push(transform(&tree.root, "object_sensed", ns, &sensed_pose.to_isometry()));
    }
    rec.write_proto("/tf", ns, &FrameTransforms { transforms })?;
    let object_update = SceneUpdate { deletions: vec![], entities: vec![scene::object_entity(&object.shape, ns)] };
    rec.write_proto("/scene/object", ns, &object_update)?;
    let command: Option<&JointCommand> = record.command.as_ref();
    let contacts = SceneUpdate {
        deletions: vec![],
        entities: vec![scene::contact_entity(&record.truth, &record.sensed, command)],
    };
    rec.write_proto("/scene/contacts", ns, &contacts)?;

    let named = |values: &[f64]| -> serde_json::Map<String, serde_json::Value> {
        JOINT_NAMES.iter().zip(values).map(|(n, v)| (n.to_string(), json!(finite_or_null(*v)))).collect()
    };
    let seq = record.state.header.seq;
    let joints = json!({
        "seq": seq,
        "angles_rad": named(&q),
        "targets_rad": command.map(|c| named(&c.target_joint_angles_rad)),
    });
    rec.write_json("/joints", ns, &joints)?;
    let sensed = &record.sensed.fingertips;
    let forces = json!({
        "sensed_n": (0..FINGERS).map(|i| finite_or_null(sensed[i].force_n)).collect::<Vec<_>>(),
        "planned_n": command.map(|c| c.planned_force_n.map(finite_or_null)),
        "true_n": record.truth.contacts.map(|c| c.force_n),
        "in_contact": sensed.map(|c| c.in_contact != 0),
    });
    rec.write_json("/forces", ns, &forces)?;
    rec.write_json(
        "/phase",
        ns,
        &json!({ "seq": seq, "phase": record.state.header.phase().map_or("unknown", Phase::name) }),
    )
}

/// JSON has no NaN: a corrupt reading (fault injection) is written as null.
fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}
