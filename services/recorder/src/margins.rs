//! `margins.svg`: each joint's distance to its nearer limit over the episode, one panel per
//! finger, the 0.02 rad band that counts as "at the limit" shaded. Beside `forces.svg`.

use super::RecorderError;
use super::plot::finger_panels;
use inhand_frames::{JOINTS, Phase, SimState};
use inhand_metrics::{JointMargins, MarginTally, NEAR_LIMIT_RAD};
use inhand_model::hand::{FINGER_NAMES, Finger, HandModel, JOINT_NAMES};
use plotters::prelude::*;
use std::path::Path;

/// The margins shown: what lies further from a limit is drawn at this height.
const SHOWN_MAX_RAD: f64 = 0.4;

/// The margins of an episode as it is recorded: the tally for `summary.json` and the series
/// for the figure.
#[derive(Debug, Clone)]
pub struct Margins {
    tally: MarginTally,
    samples: Vec<(f64, [f64; JOINTS])>,
    /// Where each phase begins: (time, phase).
    phases: Vec<(f64, Phase)>,
}

impl Default for Margins {
    fn default() -> Self {
        Self { tally: MarginTally::new(HandModel::shadow().joint_limits()), samples: Vec::new(), phases: Vec::new() }
    }
}

impl Margins {
    /// Adds the measured joint angles of one cycle's true state.
    pub fn add(&mut self, state: &SimState) {
        let t = state.header.sim_time_ns as f64 * 1e-9;
        if let Some(phase) = state.header.phase()
            && self.phases.last().is_none_or(|&(_, p)| p != phase)
        {
            self.phases.push((t, phase));
        }
        if let Some(margins) = self.tally.add(&state.joint_angles_rad) {
            self.samples.push((t, margins));
        }
    }

    /// Per joint: the share of cycles within 0.02 rad of a limit and the smallest margin.
    pub fn by_joint(&self) -> JointMargins {
        self.tally.margins_by_joint()
    }

    pub fn write_svg(&self, path: &Path, title: &str) -> Result<(), RecorderError> {
        self.draw(path, title).map_err(|message| RecorderError::Output { file: path.display().to_string(), message })
    }

    fn draw(&self, path: &Path, title: &str) -> Result<(), String> {
        let fail = |e: &dyn std::fmt::Display| e.to_string();
        let t_end = self.samples.last().map_or(1.0, |s| s.0.max(1e-3));
        let floor = self.samples.iter().flat_map(|(_, m)| m.iter()).copied().fold(0.0f64, f64::min) - 0.01;
        let colours = [BLUE, RED, RGBColor(0, 140, 0), RGBColor(200, 120, 0), MAGENTA];
        let y_desc = |i: usize| format!("{} margin (rad)", FINGER_NAMES[i]);
        finger_panels(path, title, t_end, floor..SHOWN_MAX_RAD, y_desc, |i, chart| {
            let band = Rectangle::new([(0.0, floor), (t_end, NEAR_LIMIT_RAD)], RGBColor(255, 225, 225).filled());
            chart.draw_series(std::iter::once(band)).map_err(|e| fail(&e))?;
            for &(start, phase) in &self.phases {
                let line = PathElement::new(vec![(start, floor), (start, SHOWN_MAX_RAD)], BLACK.mix(0.3));
                chart.draw_series(std::iter::once(line)).map_err(|e| fail(&e))?;
                if i == 0 {
                    let text = Text::new(phase.name(), (start + 0.01 * t_end, 0.9 * SHOWN_MAX_RAD), ("sans-serif", 12));
                    chart.draw_series(std::iter::once(text)).map_err(|e| fail(&e))?;
                }
            }
            for (c, j) in Finger::ALL[i].joint_range().enumerate() {
                let colour = colours[c % colours.len()];
                let points = self.samples.iter().map(|(t, m)| (*t, m[j].min(SHOWN_MAX_RAD)));
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                    .map_err(|e| fail(&e))?
                    .label(JOINT_NAMES[j])
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(|e| fail(&e))
        })
    }
}
