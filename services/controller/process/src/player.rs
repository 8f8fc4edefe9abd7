//! The commands of a recorded episode, for the controller stage's open-loop replay
//! (`--play-commands LOG`): each state is answered with the command recorded for its cycle,
//! computing nothing, so a simulator is driven by a recorded episode's commands through the
//! same processes and protocol.

use inhand_frames::{COMMAND_FLAG_HELD, FrameHeader, JointCommand, SimState};
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::log::{LogError, read_log};
use std::path::Path;

/// A log that cannot be played.
#[derive(Debug, thiserror::Error)]
#[error("--play-commands {file}: {message}")]
pub struct PlayError {
    file: String,
    message: String,
}

impl Classify for PlayError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

pub struct CommandPlayer {
    /// The recorded commands, by cycle.
    commands: Vec<JointCommand>,
}

impl CommandPlayer {
    /// The commands of a log, in cycle order; a log cut short plays what it has.
    pub fn from_log(path: &Path) -> Result<Self, PlayError> {
        let fail = |message: String| PlayError { file: path.display().to_string(), message };
        let log = read_log(path).map_err(|e: LogError| fail(e.to_string()))?;
        let commands: Vec<JointCommand> = log.records.iter().filter_map(|r| r.command).collect();
        if commands.is_empty() {
            return Err(fail("the log holds no command".into()));
        }
        Ok(Self { commands })
    }

    /// The recorded command of the state's cycle, stamped for this run. Past the log's end it
    /// holds the last recorded targets (flagged held).
    pub fn answer(&self, state: &SimState) -> JointCommand {
        let (recorded, flags) = match self.commands.get(state.header.seq as usize) {
            Some(c) if c.header.seq == state.header.seq => (*c, c.header.flags),
            _ => (*self.commands.last().expect("from_log refuses a log without commands"), COMMAND_FLAG_HELD),
        };
        let header = FrameHeader { flags, send_time_ns: 0, recv_time_ns: 0, ..state.header };
        JointCommand { header, ..recorded }
    }
}
