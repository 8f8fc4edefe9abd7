//! The simulator as a component of a run: the runtime's source role over the rapier episode.
//! It owns time and the episode's phases; the runtime publishes each state, filters the
//! commands that answer it and paces the steps (lockstep or real time).

use crate::Simulation;
use crate::scene::SceneError;
use iceoryx2::prelude::Service;
use inhand_model::hand::HandModel;
use inhand_runtime::Run;
use inhand_runtime::source::SourceReport;
use inhand_runtime::source::ipc::{SourceError, run_source};

/// Why the simulator stopped: a peer, or the scene that could not be built.
pub type SimProcessError = SourceError<SceneError>;

/// Runs one episode, in lockstep or (`--realtime`) at wall-clock rate.
pub fn run<S: Service>(run: &Run) -> Result<SourceReport, SimProcessError> {
    // The run's summary names the library it stepped with; without the report it goes on.
    inhand_runtime::provenance::report_engine_library(
        &run.out,
        "rapier3d",
        inhand_runtime::provenance::RAPIER3D_VERSION,
    );
    run_source::<S, _, _>(&run.context(), HandModel::shadow().joint_limits(), |run_tag| {
        Simulation::for_episode(&run.episode, run_tag)
    })
}

#[cfg(test)]
mod tests {
    //! The simulator as a source, driven by the runtime's loops in memory over the real rapier
    //! episode: what it does with a corrupt command, another run's command, a silent
    //! controller, a recorder that falls behind, and the episode's end, in both pacings.
    use super::*;
    use inhand_frames::component::Component;
    use inhand_frames::{FrameHeader, JOINTS, JointCommand, SimState};
    use inhand_runtime::memory::{Answer, MemorySourceRun, run_source_in_memory};
    use inhand_runtime::peer::PeerError;
    use inhand_runtime::run::run_tag;
    use inhand_runtime::source::Pacing;
    use inhand_runtime::{EpisodeArgs, RunOptions};
    use std::time::Duration;

    const RUN: &str = "unit";

    fn simulation() -> Simulation {
        let run = RunOptions::lockstep(EpisodeArgs::default(), RUN, "unused").resolve().expect("valid");
        Simulation::for_episode(&run.episode, run_tag(RUN)).expect("scene")
    }

    fn limits() -> [(f64, f64); JOINTS] {
        HandModel::shadow().joint_limits()
    }

    /// The command holding the state's joints where they are (within their limits: a servo
    /// may sag past one), answering it.
    fn hold(state: &SimState) -> JointCommand {
        let mut targets = state.joint_angles_rad;
        for (q, (lo, hi)) in targets.iter_mut().zip(limits()) {
            *q = q.clamp(lo, hi);
        }
        JointCommand {
            header: FrameHeader { seq: state.header.seq, run_tag: state.header.run_tag, ..FrameHeader::ZERO },
            target_joint_angles_rad: targets,
            reference_pose_palm: state.object_pose_palm,
            planned_force_n: [0.0; 4],
        }
    }

    fn run(pacing: Pacing, answer: &mut dyn FnMut(&SimState) -> Answer) -> MemorySourceRun {
        run_source_in_memory(&mut simulation(), limits(), pacing, run_tag(RUN), answer, &[])
    }

    fn answered(commands: Vec<JointCommand>) -> Answer {
        Answer { commands, ack: true }
    }

    #[test]
    fn an_answered_episode_ends_at_the_recorders_last_acknowledgement() {
        let done = run(Pacing::Lockstep, &mut |s| answered(vec![hold(s)]));
        assert!(done.result.is_ok(), "{:?}", done.result);
        let last = done.states.last().expect("states").header;
        assert_eq!(last.phase(), Some(inhand_frames::Phase::Done));
        assert_eq!(done.report.cycles, last.seq);
        assert_eq!(done.states.len() as u64, last.seq + 1, "one state a cycle, none after the last");
        // The recorder is rung once a batch; only the last ground truth wakes it itself.
        assert_eq!(done.recorder_rings, last.seq / inhand_runtime::transport::RECORDER_BATCH);
        let woke: Vec<_> = done.truths.iter().filter(|(_, w)| !w.is_empty()).collect();
        assert_eq!(woke.len(), 1);
        assert_eq!(woke[0].1, [Component::Recorder]);
        // Its rejection counts go to the recorder once, before the last state.
        assert_eq!(done.rejections.len(), 1);
        assert_eq!(done.rejections[0].1, [Component::Recorder]);
    }

    #[test]
    fn a_corrupt_command_is_counted_and_the_joints_hold() {
        let done = run(Pacing::Lockstep, &mut |s| {
            let mut c = hold(s);
            if s.header.seq == 5 {
                c.target_joint_angles_rad[3] = f64::NAN;
            }
            if s.header.seq == 6 {
                c.target_joint_angles_rad[0] = 10.0;
            }
            answered(vec![c])
        });
        assert!(done.result.is_ok(), "{:?}", done.result);
        let counts = done.report.rejected;
        assert_eq!((counts.non_finite, counts.out_of_range), (1, 1));
        assert!(done.states.iter().all(|s| s.joint_angles_rad.iter().all(|q| q.is_finite())));
        assert_eq!(done.rejections[0].0.non_finite, 1);
    }

    #[test]
    fn another_runs_command_is_counted_never_applied() {
        let done = run(Pacing::Lockstep, &mut |s| {
            let mut foreign = hold(s);
            foreign.header.run_tag = !foreign.header.run_tag;
            foreign.target_joint_angles_rad = [f64::NAN; JOINTS];
            answered(vec![foreign, hold(s)])
        });
        assert!(done.result.is_ok(), "{:?}", done.result);
        assert_eq!(done.report.rejected.other_run, done.report.cycles);
        assert_eq!(done.report.rejected.non_finite, 0, "never checked, let alone applied");
    }

    #[test]
    fn a_silent_controller_is_named_after_the_peer_timeout() {
        let done = run(Pacing::Lockstep, &mut |s| answered(if s.header.seq < 3 { vec![hold(s)] } else { vec![] }));
        let Err(PeerError::Silent { what, seq, who, .. }) = &done.result else { panic!("{:?}", done.result) };
        assert_eq!((what.as_str(), *seq, who.as_str()), ("command", 3, "inhand-controller"));
        assert_eq!(done.waited, Duration::from_secs(2));
    }

    #[test]
    fn a_recorder_that_falls_behind_stops_the_simulator_within_its_lag() {
        let done = run(Pacing::Lockstep, &mut |s| Answer { commands: vec![hold(s)], ack: false });
        let Err(PeerError::Silent { what, seq, who, .. }) = &done.result else { panic!("{:?}", done.result) };
        assert_eq!((what.as_str(), who.as_str()), ("recorder acknowledgement", "inhand-recorder"));
        assert_eq!(*seq, inhand_runtime::transport::RECORDER_LAG);
    }

    #[test]
    fn a_dead_controller_is_named_with_the_cycle_it_owed() {
        let mut simulation = simulation();
        let done = run_source_in_memory(
            &mut simulation,
            limits(),
            Pacing::Lockstep,
            run_tag(RUN),
            &mut |_| Answer::default(),
            &[Component::Controller],
        );
        let Err(e @ PeerError::Died { seq: 0, .. }) = &done.result else { panic!("{:?}", done.result) };
        assert!(e.to_string().starts_with("inhand-controller died"), "{e}");
    }

    #[test]
    fn in_real_time_a_missing_answer_is_a_stale_step_not_a_stop() {
        let period = Duration::from_millis(10);
        let done = run(Pacing::Realtime { period, spin: false }, &mut |s| {
            answered(if s.header.seq % 2 == 0 { vec![hold(s)] } else { vec![] })
        });
        assert!(done.result.is_ok(), "{:?}", done.result);
        let last = done.truths.last().expect("truths").0;
        assert_eq!(u64::from(last.stale_steps), last.header.seq / 2);
        assert_eq!(last.deadline_misses, 0, "the virtual clock is never late");
        // The recorder is rung every cycle in real time.
        assert_eq!(done.recorder_rings, last.header.seq);
        assert!(done.waited >= period * (last.header.seq as u32));
    }
}
