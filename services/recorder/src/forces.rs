//! `forces.svg`: each fingertip's sensed and planned contact force over the episode, one panel
//! per finger, the phases shaded. SVG with the embedded font, as the trajectory plot.

use super::RecorderError;
use super::plot::finger_panels;
use inhand_frames::{FINGERS, JointCommand, Phase, SimState};
use plotters::prelude::*;
use std::path::Path;

use inhand_model::hand::FINGER_NAMES;

/// One cycle's forces: time (s), sensed and planned magnitude (N) per finger.
type Sample = (f64, [f64; FINGERS], [f64; FINGERS]);

/// The forces of an episode as it is recorded.
#[derive(Debug, Default, Clone)]
pub struct Forces {
    samples: Vec<Sample>,
    /// Where each phase begins: (time, phase).
    phases: Vec<(f64, Phase)>,
}

impl Forces {
    pub fn add(&mut self, sensed: &SimState, command: &JointCommand) {
        let t = sensed.header.sim_time_ns as f64 / 1e9;
        if let Some(phase) = sensed.header.phase()
            && self.phases.last().is_none_or(|&(_, p)| p != phase)
        {
            self.phases.push((t, phase));
        }
        let sensed_n = std::array::from_fn(|i| sensed.fingertips[i].force_n);
        self.samples.push((t, sensed_n, command.planned_force_n));
    }

    /// The phases as spans (start, end, phase) up to the last sample.
    fn phase_spans(&self) -> Vec<(f64, f64, Phase)> {
        let end = self.samples.last().map_or(0.0, |s| s.0);
        let mut spans: Vec<(f64, f64, Phase)> = Vec::new();
        for (k, &(start, phase)) in self.phases.iter().enumerate() {
            let stop = self.phases.get(k + 1).map_or(end, |next| next.0);
            spans.push((start, stop, phase));
        }
        spans
    }

    pub fn write_svg(&self, path: &Path, title: &str) -> Result<(), RecorderError> {
        self.draw(path, title).map_err(|message| RecorderError::Output { file: path.display().to_string(), message })
    }

    fn draw(&self, path: &Path, title: &str) -> Result<(), String> {
        let fail = |e: &dyn std::fmt::Display| e.to_string();
        let t_end = self.samples.last().map_or(1.0, |s| s.0.max(1e-3));
        // Finite readings only: a corrupt state (NaN) is not drawn.
        let top = self.samples.iter().flat_map(|(_, s, p)| s.iter().chain(p)).copied().filter(|f| f.is_finite());
        let f_max = top.fold(0.5f64, f64::max) * 1.1;
        let y_desc = |i: usize| format!("{} (N)", FINGER_NAMES[i]);
        finger_panels(path, title, t_end, 0.0..f_max, y_desc, |i, chart| {
            for (start, stop, phase) in self.phase_spans() {
                let shade = match phase {
                    Phase::Grasp => RGBColor(230, 230, 230),
                    Phase::Stabilise => RGBColor(255, 243, 205),
                    Phase::Manipulate => RGBColor(220, 240, 220),
                    Phase::Done => WHITE,
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new([(start, 0.0), (stop, f_max)], shade.filled())))
                    .map_err(|e| fail(&e))?;
                if i == 0 {
                    let text = Text::new(phase.name(), (start + 0.01 * t_end, 0.93 * f_max), ("sans-serif", 12));
                    chart.draw_series(std::iter::once(text)).map_err(|e| fail(&e))?;
                }
            }
            let finite = |f: f64| f.is_finite();
            let sensed = self.samples.iter().filter(|s| finite(s.1[i])).map(|s| (s.0, s.1[i]));
            // The planned line on top: noisy readings would hide it; the sensed one is lighter.
            let planned = self.samples.iter().filter(|s| finite(s.2[i])).map(|s| (s.0, s.2[i]));
            chart
                .draw_series(LineSeries::new(sensed, BLUE.mix(0.55).stroke_width(1)))
                .map_err(|e| fail(&e))?
                .label("sensed")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLUE.mix(0.55).stroke_width(2)));
            chart
                .draw_series(LineSeries::new(planned, RED.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label("planned")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RED.stroke_width(2)));
            if i == 0 {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw()
                    .map_err(|e| fail(&e))?;
            }
            Ok(())
        })
    }
}

#[cfg(test)]
mod tests {
    //! The phases become spans that tile the episode, in order.
    use super::*;
    use inhand_frames::{FrameHeader, Pose};

    fn cycle(ms: u64, phase: Phase) -> (SimState, JointCommand) {
        let header = FrameHeader { sim_time_ns: ms * 1_000_000, phase: phase as u32, ..FrameHeader::ZERO };
        let state = SimState {
            header,
            joint_angles_rad: [0.0; 17],
            fingertips: [inhand_frames::FingertipContact::NONE; FINGERS],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        };
        let command = JointCommand {
            header,
            target_joint_angles_rad: [0.0; 17],
            reference_pose_palm: Pose::IDENTITY,
            planned_force_n: [1.0; FINGERS],
        };
        (state, command)
    }

    #[test]
    fn phases_tile_the_episode() {
        let mut forces = Forces::default();
        for (ms, phase) in [
            (0, Phase::Grasp),
            (1, Phase::Grasp),
            (2, Phase::Stabilise),
            (5, Phase::Manipulate),
            (9, Phase::Manipulate),
        ] {
            let (s, c) = cycle(ms, phase);
            forces.add(&s, &c);
        }
        let spans = forces.phase_spans();
        assert_eq!(
            spans,
            [(0.0, 0.002, Phase::Grasp), (0.002, 0.005, Phase::Stabilise), (0.005, 0.009, Phase::Manipulate)]
        );
    }
}
