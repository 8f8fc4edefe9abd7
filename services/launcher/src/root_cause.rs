//! Which component's failure explains a failed run, from how each process ended (its exit
//! status, or the signal that killed it) and what the launcher itself saw (which processes
//! it had to kill, still running, after the others had given up). Never from message words.

use inhand_runtime::Component;
use inhand_runtime::exit::ExitKind;

/// How one component process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// It exited with this status (`None`: a code no component uses).
    Exited(Option<ExitKind>),
    /// A signal killed it that the launcher did not send.
    Killed(i32),
    /// Still running, silent, when the others had given up: the launcher killed it.
    Stuck,
}

/// What the launcher blames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// The component died of a signal: the others only noticed.
    Died(Component),
    /// The component failed of its own accord (bad input, a layout mismatch, its own error).
    Failed(Component),
    /// The component stopped answering and had to be killed.
    Stalled(Component),
    /// Only consequences were reported (each blames a peer): the first of them.
    Reported(Component),
}

impl Cause {
    pub fn component(self) -> Component {
        match self {
            Cause::Died(c) | Cause::Failed(c) | Cause::Stalled(c) | Cause::Reported(c) => c,
        }
    }
}

/// The cause of a run's failure, `None` when every component succeeded. `endings` are in the
/// order the launcher saw them end.
pub fn root_cause(endings: &[(Component, Ending)]) -> Option<Cause> {
    let find = |want: &dyn Fn(&Ending) -> bool| endings.iter().find(|(_, e)| want(e)).map(|(c, _)| *c);
    if let Some(c) = find(&|e| matches!(e, Ending::Killed(_))) {
        return Some(Cause::Died(c));
    }
    let own =
        |e: &Ending| matches!(e, Ending::Exited(k) if k.is_none_or(|k| k != ExitKind::Success && !k.blames_a_peer()));
    if let Some(c) = find(&own) {
        return Some(Cause::Failed(c));
    }
    if let Some(c) = find(&|e| matches!(e, Ending::Stuck)) {
        return Some(Cause::Stalled(c));
    }
    find(&|e| !matches!(e, Ending::Exited(Some(ExitKind::Success)))).map(Cause::Reported)
}

#[cfg(test)]
mod tests {
    //! One case per combination of endings a run can show.
    use super::*;
    use Component::*;
    use ExitKind::*;

    fn exited(kind: ExitKind) -> Ending {
        Ending::Exited(Some(kind))
    }

    #[test]
    fn a_clean_run_has_no_cause() {
        let all_ok: Vec<_> = Component::ALL.iter().map(|c| (*c, exited(Success))).collect();
        assert_eq!(root_cause(&all_ok), None);
    }

    #[test]
    fn a_killed_component_is_the_cause_whoever_reported_first() {
        let endings = [(Noise, exited(PeerDied)), (Recorder, exited(PeerDied)), (Simulator, Ending::Killed(9))];
        assert_eq!(root_cause(&endings), Some(Cause::Died(Simulator)));
    }

    #[test]
    fn an_own_failure_outranks_the_peers_that_noticed_it() {
        for own in [BadInput, LayoutMismatch, Internal] {
            let endings = [(Simulator, exited(PeerSilent)), (Controller, exited(own)), (Recorder, exited(PeerDied))];
            assert_eq!(root_cause(&endings), Some(Cause::Failed(Controller)), "{own:?}");
        }
        let unknown = [(Recorder, exited(PeerSilent)), (Noise, Ending::Exited(None))];
        assert_eq!(root_cause(&unknown), Some(Cause::Failed(Noise)));
    }

    #[test]
    fn a_silent_component_is_the_cause_when_the_others_only_blame_a_peer() {
        let endings = [(Simulator, exited(PeerSilent)), (Recorder, exited(PeerSilent)), (Noise, Ending::Stuck)];
        assert_eq!(root_cause(&endings), Some(Cause::Stalled(Noise)));
    }

    #[test]
    fn a_kill_outranks_an_own_failure_and_an_own_failure_a_stall() {
        let endings = [(Controller, exited(Internal)), (Noise, Ending::Stuck), (Recorder, Ending::Killed(9))];
        assert_eq!(root_cause(&endings), Some(Cause::Died(Recorder)));
        let endings = [(Noise, Ending::Stuck), (Controller, exited(LayoutMismatch))];
        assert_eq!(root_cause(&endings), Some(Cause::Failed(Controller)));
    }

    #[test]
    fn with_only_consequences_the_first_report_is_named() {
        for kind in [PeerDied, PeerSilent, PeersNotUp] {
            let endings = [(Noise, exited(Success)), (Simulator, exited(kind)), (Recorder, exited(PeerSilent))];
            assert_eq!(root_cause(&endings), Some(Cause::Reported(Simulator)), "{kind:?}");
        }
    }
}
