//! The tactile-noise injector: the simulator's perfect contacts as real tactile sensors and a
//! vision pose estimate would deliver them (`sensor`): white or correlated noise, per-episode
//! bias, tactel quantisation, force resolution, threshold contact detection, dropouts,
//! latency, pose noise. Seeded and reproducible; with every model off frames pass through bit
//! for bit, and the paper's white noise is drawn exactly as it always was.

mod detection;
mod latency;
mod ou;
mod sensor;
mod tactels;

pub use sensor::SensorModel;

use inhand_frames::validate::Rejection;
use inhand_frames::{FrameHeader, SimState};
use inhand_runtime::run::FaultPlan;
use inhand_runtime::stage::{Clock, Outputs, Stage};
use inhand_runtime::transport::topic;
use inhand_runtime::{Component, Fault, Run};

/// The noise injector as a stage of the control path: each state of the simulator, noised,
/// to the controller; faults injected on request (`--inject-fault`).
pub struct NoiseStage {
    sensors: SensorModel,
    faults: FaultPlan,
}

impl NoiseStage {
    pub fn new(run: &Run) -> Self {
        let e = &run.episode;
        Self { sensors: SensorModel::new(&e.sensing(), e.seed, e.config.timing.step_s), faults: run.faults() }
    }
}

impl Stage for NoiseStage {
    type Input = SimState;
    type Output = SimState;
    const COMPONENT: Component = Component::Noise;
    const INPUT: &'static str = topic::SIM_STATE;
    const OUTPUT: &'static str = topic::SENSED_STATE;

    fn process(&mut self, clock: Clock, state: &SimState, out: &mut Outputs<SimState>) -> Result<(), Rejection> {
        let mut noisy = self.sensors.apply(state);
        if self.faults.at(Fault::NanState, clock.seq) {
            noisy.fingertips[0].force_n = f64::NAN;
        }
        if self.faults.at(Fault::ForeignState, clock.seq) {
            let foreign = SimState { header: FrameHeader { run_tag: !noisy.header.run_tag, ..noisy.header }, ..noisy };
            out.send_waking(foreign, &[Component::Controller]);
        }
        // The recorder reads it when the simulator's batch doorbell rings; only the last
        // state, which no command answers, wakes it here (as the topology has it).
        out.send(noisy);
        if self.faults.at(Fault::RepeatState, clock.seq) {
            out.send_waking(noisy, &[Component::Controller]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    //! σ = 0 passes frames through unchanged; the same seed gives the same noise; the noise has
    //! the requested spread; forces never go negative.
    use super::*;
    use inhand_frames::{FingertipContact, Pose};
    use inhand_model::config::SensingConfig;

    /// The paper's noise alone: white Gaussian noise on each touching contact's location (σ_p per
    /// axis) and force (σ_f), forces kept non-negative.
    fn white_noise(pos_sigma_m: f64, force_sigma_n: f64, seed: u64) -> SensorModel {
        let config = SensingConfig { position_sigma_m: pos_sigma_m, force_sigma_n, ..SensingConfig::default() };
        SensorModel::new(&config, seed, 0.001)
    }

    fn state() -> SimState {
        let touching =
            FingertipContact { location_palm_m: [0.01, -0.04, 0.12], force_n: 0.2, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader::ZERO,
            joint_angles_rad: [0.3; 17],
            fingertips: [touching, touching, FingertipContact::NONE, touching],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    #[test]
    fn zero_sigma_passes_frames_through_unchanged() {
        let mut injector = white_noise(0.0, 0.0, 3);
        assert_eq!(injector.apply(&state()), state());
    }

    #[test]
    fn the_same_seed_gives_the_same_noise_and_another_seed_other_noise() {
        let run = |seed| {
            let mut injector = white_noise(0.005, 0.3, seed);
            (0..50).map(|_| injector.apply(&state())).collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn noise_has_the_requested_spread_and_spares_what_it_must() {
        let mut injector = white_noise(0.005, 0.3, 11);
        let n = 20_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n {
            let noisy = injector.apply(&state());
            let dx = noisy.fingertips[0].location_palm_m[0] - 0.01;
            sum += dx;
            sum_sq += dx * dx;
            assert!(noisy.fingertips.iter().all(|t| t.force_n >= 0.0));
            assert_eq!(noisy.fingertips[2], FingertipContact::NONE, "no contact, no noise");
            assert_eq!(noisy.joint_angles_rad, state().joint_angles_rad);
            assert_eq!(noisy.object_pose_palm, state().object_pose_palm);
        }
        let mean = sum / n as f64;
        let sd = (sum_sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 2e-4 && (sd - 0.005).abs() < 2e-4, "mean {mean}, σ {sd}");
    }

    mod stage {
        //! The noise stage driven by the runtime's loop in memory.
        use super::*;
        use inhand_frames::Phase;
        use inhand_runtime::memory::run_in_memory;
        use inhand_runtime::run::run_tag;
        use inhand_runtime::{EpisodeArgs, RunOptions};

        fn stage(fault: Fault) -> NoiseStage {
            let options = RunOptions::lockstep(EpisodeArgs::default(), "unit", "unused");
            NoiseStage::new(&RunOptions { inject_fault: fault, ..options }.resolve().expect("valid"))
        }

        fn at(seq: u64, phase: Phase) -> SimState {
            SimState {
                header: FrameHeader { seq, run_tag: run_tag("unit"), phase: phase as u32, ..FrameHeader::ZERO },
                ..state()
            }
        }

        #[test]
        fn states_pass_on_stamped_to_the_controller_and_the_last_wakes_the_recorder_too() {
            let run =
                run_in_memory(&mut stage(Fault::None), [at(0, Phase::Grasp), at(1, Phase::Done)], run_tag("unit"), &[]);
            assert!(run.result.is_ok());
            let (first, wake) = &run.sent[0];
            assert_eq!(wake, &[Component::Controller]);
            assert_eq!(first.fingertips, state().fingertips, "σ = 0 changes no reading");
            assert!(first.header.recv_time_ns > 0 && first.header.send_time_ns > first.header.recv_time_ns);
            assert_eq!(run.sent[1].1, [Component::Controller, Component::Recorder]);
        }

        #[test]
        fn injected_faults_start_at_the_first_state_and_only_wake_the_controller() {
            let inputs = [at(0, Phase::Grasp), at(1, Phase::Done)];
            let run = run_in_memory(&mut stage(Fault::ForeignState), inputs, run_tag("unit"), &[]);
            let tags: Vec<u64> = run.frames().iter().map(|f| f.header.run_tag).collect();
            assert_eq!(tags, [!run_tag("unit"), run_tag("unit"), run_tag("unit")]);
            assert_eq!(run.sent[0].1, [Component::Controller]);
            let run = run_in_memory(&mut stage(Fault::RepeatState), [at(0, Phase::Grasp)], run_tag("unit"), &[]);
            assert_eq!(run.frames().len(), 2);
            let run = run_in_memory(&mut stage(Fault::NanState), [at(0, Phase::Grasp)], run_tag("unit"), &[]);
            assert!(run.frames()[0].fingertips[0].force_n.is_nan());
        }

        #[test]
        fn a_corrupt_state_passes_on_as_corrupt_for_the_controller_to_reject() {
            let mut corrupt = at(0, Phase::Grasp);
            corrupt.fingertips[2].location_palm_m[1] = f64::NAN;
            corrupt.object_pose_palm.position_m[0] = f64::INFINITY;
            // Ideal sensing passes it on bit for bit, the realistic sensors without a panic.
            let run = run_in_memory(&mut stage(Fault::None), [corrupt, at(1, Phase::Done)], run_tag("unit"), &[]);
            assert!(run.result.is_ok(), "{:?}", run.result);
            assert!(run.frames()[0].fingertips[2].location_palm_m[1].is_nan());
            assert!(run.frames()[0].object_pose_palm.position_m[0].is_infinite());
            let run = run_in_memory(&mut noisy_stage(), [corrupt, at(1, Phase::Done)], run_tag("unit"), &[]);
            assert!(run.result.is_ok(), "{:?}", run.result);
            assert_eq!(run.frames().len(), 2, "answered, and the episode still ends");
        }

        #[test]
        fn another_runs_and_repeated_states_are_counted_never_passed_on() {
            let foreign =
                SimState { header: FrameHeader { run_tag: !run_tag("unit"), ..at(0, Phase::Grasp).header }, ..state() };
            let inputs = [foreign, at(0, Phase::Grasp), at(0, Phase::Grasp), at(1, Phase::Done)];
            let run = run_in_memory(&mut noisy_stage(), inputs, run_tag("unit"), &[]);
            assert!(run.result.is_ok(), "{:?}", run.result);
            let seqs: Vec<u64> = run.frames().iter().map(|s| s.header.seq).collect();
            assert_eq!(seqs, [0, 1]);
            assert_eq!((run.report.rejected.other_run, run.report.rejected.repeats), (1, 1));
        }

        /// The realistic sensors, which draw noise, delay and drop readings.
        fn noisy_stage() -> NoiseStage {
            let args = EpisodeArgs {
                settings: inhand_runtime::Settings {
                    sensor: Some(inhand_model::config::SensorPreset::Realistic),
                    ..Default::default()
                },
                ..EpisodeArgs::default()
            };
            NoiseStage::new(&RunOptions::lockstep(args, "unit", "unused").resolve().expect("valid"))
        }

        #[test]
        fn a_silent_simulator_is_named() {
            let run = run_in_memory(&mut stage(Fault::None), [at(0, Phase::Grasp)], run_tag("unit"), &[]);
            assert_eq!(
                run.result.expect_err("silent").to_string(),
                "no sim_state for cycle 1 within 2 s: inhand-sim-rapier stopped answering"
            );
        }
    }
}
