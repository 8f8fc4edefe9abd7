//! The names and sizes of a run's iceoryx2 services, the same in every language: the run's
//! service-name root `inhand/<run id>/`, each component's node and wake-up event, the user's
//! iceoryx2 domain, the ports' sizes, and the run id's rules and tag.

use inhand_frames::component::Component;

/// The frame streams' names (kept with the graph that says who produces and consumes each).
pub use crate::topology::topic;

/// The wake-up event of a component, below the run's service-name root.
pub fn wake_topic(component: Component) -> String {
    wake_topic_of(component.name())
}

/// The wake-up event of `what` (a component's name).
pub fn wake_topic_of(what: &str) -> String {
    format!("wake/{what}")
}

/// A component's iceoryx2 node name in a run.
pub fn node_name(component: Component, run_id: &str) -> String {
    node_name_of(component.name(), run_id)
}

/// The node name of `what` (a component's name) in a run.
pub fn node_name_of(what: &str, run_id: &str) -> String {
    format!("{what}/{run_id}")
}

/// The iceoryx2 domain of a user's runs: the prefix of its files in /dev/shm and the
/// directory of its node and service records, both per user (`{uid}`). iceoryx2's defaults
/// (`iox2_`, `/tmp/iceoryx2/`) are shared by every user of a machine, and the first user's
/// directory (0750) locks the others out.
pub const PREFIX_PATTERN: &str = "inhand_{uid}_";
pub const ROOT_PATH_PATTERN: &str = "/dev/shm/inhand-iceoryx2-{uid}/";

/// The effective user id of this process.
pub fn uid() -> u32 {
    // SAFETY: geteuid(2) has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The full iceoryx2 service name of a topic of a run.
pub fn service_name(run_id: &str, topic: &str) -> String {
    format!("inhand/{run_id}/{topic}")
}

/// In lockstep the simulator wakes the recorder once every this many cycles (and at the last
/// state): the recorder then writes the batch at once, off the control path, instead of
/// taking a context switch and a write every cycle.
pub const RECORDER_BATCH: u64 = 32;
/// The simulator never runs more than this many cycles ahead of the recorder's acknowledgement:
/// a wake-up's batch, and the next one while the recorder writes.
pub const RECORDER_LAG: u64 = 2 * RECORDER_BATCH;
/// Frames a producer may send a cycle that the recorder still holds unread until its batch: a
/// controller's command and up to three strays (another run's, a repeat), the most the fuzz
/// target over processes sends (`tests/tests/fuzz_python.rs`). More, and the oldest unread
/// frames are dropped: the recorder misses those cycles and the episode ends as a timeout.
pub const FRAMES_PER_CYCLE: usize = 4;
/// Frames a subscriber may hold unread: the recorder's lag of frames per cycle, and a few more.
pub const SUBSCRIBER_BUFFER: usize = FRAMES_PER_CYCLE * RECORDER_LAG as usize + 8;
/// Publishers per stream: each has one producer.
pub const MAX_PUBLISHERS: usize = 1;
/// Subscribers per stream.
pub const MAX_SUBSCRIBERS: usize = 4;
/// Frames a late subscriber is given: none (lockstep needs none).
pub const HISTORY_SIZE: usize = 0;

/// A run id that cannot name files in /dev/shm.
#[derive(Debug, thiserror::Error)]
#[error("run id {0:?} must be 1–40 characters of A–Z, a–z, 0–9, '-' or '_'")]
pub struct RunIdError(pub String);

/// A stable 64-bit tag of the run id (FNV-1a), carried in every frame header.
pub fn run_tag(run_id: &str) -> u64 {
    run_id.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// Checks a run id: it becomes part of file names in /dev/shm.
pub fn validate_run_id(run_id: &str) -> Result<(), RunIdError> {
    let ok = !run_id.is_empty()
        && run_id.len() <= 40
        && run_id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok { Ok(()) } else { Err(RunIdError(run_id.to_string())) }
}
