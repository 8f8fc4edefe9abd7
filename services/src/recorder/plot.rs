//! The object's trajectory against its reference over the manipulate phase, as the paper's
//! Fig. 7–9 show it: displacement along y for `translate-y`, the angle about y for
//! `rotate-y`, the x–z path for `figure-eight`. SVG, with an embedded font (no system fonts).

use super::RecorderError;
use inhand_shared::episode::Episode;
use inhand_shared::frames::{GroundTruth, JointCommand, Phase};
use inhand_shared::hand::palm_in_world;
use inhand_shared::task::Task;
use nalgebra::{Isometry3, Vector3};
use plotters::prelude::*;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// One sample: time, achieved and reference displacement (m), achieved and reference angle
/// about y (rad), all relative to the start of the manipulate phase.
type Sample = (f64, Vector3<f64>, Vector3<f64>, f64, f64);
/// A plotted line and its colour.
type Line = (Vec<(f64, f64)>, RGBColor);

/// Samples of the manipulate phase, relative to the object's pose at its start.
#[derive(Debug, Default, Clone)]
pub struct Trajectory {
    start: Option<(u64, Isometry3<f64>)>,
    samples: Vec<Sample>,
}

impl Trajectory {
    pub fn add(&mut self, truth: &GroundTruth, command: &JointCommand) {
        if truth.header.phase() != Some(Phase::Manipulate) {
            return;
        }
        let object = truth.object_pose_world.to_isometry();
        let (t0, start) = *self.start.get_or_insert((truth.header.sim_time_ns, object));
        let reference = palm_in_world() * command.reference_pose_palm.to_isometry();
        let signed_y_angle = |pose: &Isometry3<f64>| {
            let turn = pose.rotation * start.rotation.inverse();
            turn.scaled_axis().y
        };
        self.samples.push((
            (truth.header.sim_time_ns - t0) as f64 * 1e-9,
            object.translation.vector - start.translation.vector,
            reference.translation.vector - start.translation.vector,
            signed_y_angle(&object),
            signed_y_angle(&reference),
        ));
    }

    /// Writes the plot; an episode that never reached manipulation gets an empty frame.
    pub fn write_svg(&self, path: &Path, episode: &Episode) -> Result<(), RecorderError> {
        let fail = |e: String| RecorderError::Output { file: path.display().to_string(), message: e };
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
        let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let title = format!("{} {}: object (blue) vs reference (red)", episode.object.name, episode.task.name());
        let (series, x_label, y_label): (Vec<Line>, &str, &str) = match episode.task {
            Task::TranslateY => (
                vec![
                    (self.samples.iter().map(|s| (s.0, s.1.y * 1e3)).collect(), BLUE),
                    (self.samples.iter().map(|s| (s.0, s.2.y * 1e3)).collect(), RED),
                ],
                "time in the manipulate phase (s)",
                "displacement along y (mm)",
            ),
            Task::RotateY => (
                vec![
                    (self.samples.iter().map(|s| (s.0, s.3)).collect(), BLUE),
                    (self.samples.iter().map(|s| (s.0, s.4)).collect(), RED),
                ],
                "time in the manipulate phase (s)",
                "rotation about y (rad)",
            ),
            Task::FigureEight => (
                vec![
                    (self.samples.iter().map(|s| (s.1.x * 1e3, s.1.z * 1e3)).collect(), BLUE),
                    (self.samples.iter().map(|s| (s.2.x * 1e3, s.2.z * 1e3)).collect(), RED),
                ],
                "x (mm)",
                "z (mm)",
            ),
        };
        let bounds = |f: fn(&(f64, f64)) -> f64| {
            let values = series.iter().flat_map(|(p, _)| p.iter().map(f));
            let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            if lo > hi { (0.0, 1.0) } else { (lo - 0.05 * (hi - lo + 1e-9), hi + 0.05 * (hi - lo + 1e-9)) }
        };
        let (x0, x1) = bounds(|p| p.0);
        let (y0, y1) = bounds(|p| p.1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(e.to_string()))?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| fail(e.to_string()))?;
        for (points, color) in series {
            chart.draw_series(LineSeries::new(points, color.stroke_width(2))).map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))
    }
}
