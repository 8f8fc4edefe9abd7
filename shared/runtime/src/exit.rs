//! How a component ends: its exit status says what kind of failure it was, so that the
//! launcher finds a run's root cause from statuses, never from the words of a message. Every
//! component prints one line `<process>: error: <message>` and exits with one of these.

use crate::run::RunError;
use crate::transport::TransportError;

/// A component's exit status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ExitKind {
    Success = 0,
    /// A failure of its own: shared memory, files, the physics scene.
    Internal = 1,
    /// Its arguments, config or object file were bad.
    BadInput = 2,
    /// A peer of the run died (its iceoryx2 node is dead).
    PeerDied = 3,
    /// A peer is alive but stopped answering within the timeout.
    PeerSilent = 4,
    /// A peer speaks other frame layouts (another version).
    LayoutMismatch = 5,
    /// Peers never came up within the start-up timeout.
    PeersNotUp = 6,
}

impl ExitKind {
    pub const ALL: [ExitKind; 7] = [
        ExitKind::Success,
        ExitKind::Internal,
        ExitKind::BadInput,
        ExitKind::PeerDied,
        ExitKind::PeerSilent,
        ExitKind::LayoutMismatch,
        ExitKind::PeersNotUp,
    ];

    pub fn code(self) -> u8 {
        self as u8
    }

    /// The kind of an exit code; `None` for a code no component uses.
    pub fn from_code(code: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| i32::from(k.code()) == code)
    }

    /// Whether the failure only reports what happened to a peer (a consequence, not a cause).
    pub fn blames_a_peer(self) -> bool {
        matches!(self, ExitKind::PeerDied | ExitKind::PeerSilent | ExitKind::PeersNotUp)
    }

    /// The snake_case name (the contract other languages check).
    pub fn name(self) -> &'static str {
        match self {
            ExitKind::Success => "success",
            ExitKind::Internal => "internal",
            ExitKind::BadInput => "bad_input",
            ExitKind::PeerDied => "peer_died",
            ExitKind::PeerSilent => "peer_silent",
            ExitKind::LayoutMismatch => "layout_mismatch",
            ExitKind::PeersNotUp => "peers_not_up",
        }
    }
}

/// An error that knows what kind of failure it is.
pub trait Classify {
    fn exit_kind(&self) -> ExitKind;
}

impl Classify for TransportError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            TransportError::PeerDied { .. } => ExitKind::PeerDied,
            TransportError::LayoutMismatch { .. } => ExitKind::LayoutMismatch,
            TransportError::BadRunId(_) => ExitKind::BadInput,
            _ => ExitKind::Internal,
        }
    }
}

impl Classify for crate::peer::PeerError {
    fn exit_kind(&self) -> ExitKind {
        use crate::peer::PeerError;
        match self {
            PeerError::Transport(e) => e.exit_kind(),
            PeerError::NotUp { .. } => ExitKind::PeersNotUp,
            PeerError::Silent { .. } => ExitKind::PeerSilent,
            PeerError::Died { .. } => ExitKind::PeerDied,
            PeerError::Source(_) => ExitKind::Internal,
        }
    }
}

impl<E> Classify for crate::source::ipc::SourceError<E> {
    fn exit_kind(&self) -> ExitKind {
        match self {
            crate::source::ipc::SourceError::Peer(e) => e.exit_kind(),
            // Building the scene failed on a validated episode: a fault of inhand's.
            crate::source::ipc::SourceError::Build(_) => ExitKind::Internal,
        }
    }
}

impl Classify for RunError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

/// Every component's command line: the run's options.
#[cfg(feature = "clap")]
#[derive(Debug, clap::Parser)]
#[command(version)]
struct ComponentArgs {
    #[command(flatten)]
    run: crate::run::RunOptions,
}

#[cfg(feature = "clap")]
/// The run of a component whose `main` is not Rust's (the Python bridge's simulator) from its
/// command line (without the program's name), or the kind and message of what is wrong.
pub fn component_run(process: &'static str, argv: &[String]) -> Result<crate::run::Run, (ExitKind, String)> {
    use clap::Parser;
    let args = ComponentArgs::try_parse_from(std::iter::once(process.to_string()).chain(argv.iter().cloned()))
        .map_err(|e| (ExitKind::BadInput, e.to_string().lines().next().unwrap_or_default().to_string()))?;
    args.run.resolve_component().map_err(|e| (e.exit_kind(), e.to_string()))
}

#[cfg(feature = "clap")]
/// The `main` of a component binary: parse the run's options, validate them, run `body`,
/// and turn any error into one line on stderr and the exit status of its kind.
pub fn component_main<E: std::fmt::Display + Classify>(
    process: &'static str,
    about: &'static str,
    body: impl FnOnce(&crate::run::Run) -> Result<(), E>,
) -> std::process::ExitCode {
    use clap::{CommandFactory, FromArgMatches};

    crate::logging::init();
    let matches = ComponentArgs::command().name(process).about(about).get_matches();
    let args = match ComponentArgs::from_arg_matches(&matches) {
        Ok(args) => args,
        Err(e) => e.exit(),
    };
    let fail = |kind: ExitKind, message: &dyn std::fmt::Display| {
        eprintln!("{process}: error: {message}");
        std::process::ExitCode::from(kind.code())
    };
    let run = match args.run.resolve_component() {
        Ok(run) => run,
        Err(e) => return fail(e.exit_kind(), &e),
    };
    match body(&run) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => fail(e.exit_kind(), &e),
    }
}
