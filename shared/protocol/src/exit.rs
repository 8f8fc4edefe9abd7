//! How a component ends: its exit status says what kind of failure it was, so that the
//! launcher finds a run's root cause from statuses, never from the words of a message. Every
//! component prints one line `<process>: error: <message>` and exits with one of these.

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
