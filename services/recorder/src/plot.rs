//! The object's trajectory against its reference over the manipulate phase, as the paper's
//! Fig. 7–9 show it: displacement along y for `translate-y`, the angle about y for
//! `rotate-y`, the x–z path for `figure-eight`. SVG, with an embedded font (no system fonts).

use super::RecorderError;
use inhand_frames::{GroundTruth, JointCommand, Phase};
use inhand_model::hand::palm_in_world;
use inhand_model::task::Task;
use inhand_runtime::Episode;
use nalgebra::{Isometry3, Vector3};
use plotters::prelude::*;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Makes "sans-serif" the embedded DejaVu Sans, so plots need no system fonts.
pub fn use_embedded_font() {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
}

/// One sample: time, achieved and reference displacement (m), achieved and reference angle
/// about y (rad), all relative to the start of the manipulate phase.
type Sample = (f64, Vector3<f64>, Vector3<f64>, f64, f64);
/// A plotted line: its label, its points and its colour.
pub type Line = (String, Vec<(f64, f64)>, RGBColor);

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

    /// The achieved and the reference line as the task's figure shows them, and the axes' labels.
    pub fn lines(&self, task: Task) -> TaskLines {
        let pick = |f: fn(&Sample) -> (f64, f64), g: fn(&Sample) -> (f64, f64)| {
            (self.samples.iter().map(f).collect(), self.samples.iter().map(g).collect())
        };
        let ((achieved, reference), x_label, y_label) = match task {
            Task::TranslateY => (
                pick(|s| (s.0, s.1.y * 1e3), |s| (s.0, s.2.y * 1e3)),
                "time in the manipulate phase (s)",
                "displacement along y (mm)",
            ),
            Task::RotateY => {
                (pick(|s| (s.0, s.3), |s| (s.0, s.4)), "time in the manipulate phase (s)", "rotation about y (rad)")
            }
            Task::FigureEight => {
                (pick(|s| (s.1.x * 1e3, s.1.z * 1e3), |s| (s.2.x * 1e3, s.2.z * 1e3)), "x (mm)", "z (mm)")
            }
        };
        TaskLines { achieved, reference, x_label, y_label }
    }

    /// Writes the plot; an episode that never reached manipulation gets an empty frame.
    pub fn write_svg(&self, path: &Path, episode: &Episode) -> Result<(), RecorderError> {
        let lines = self.lines(episode.task);
        let title = format!("{} {}: object (blue) vs reference (red)", episode.object.name, episode.task.name());
        let series = [("object".to_string(), lines.achieved, BLUE), ("reference".to_string(), lines.reference, RED)];
        overlay_svg(path, &title, lines.x_label, lines.y_label, &series)
            .map_err(|message| RecorderError::Output { file: path.display().to_string(), message })
    }
}

/// A task's two lines and the labels of its axes.
#[derive(Debug, Clone)]
pub struct TaskLines {
    pub achieved: Vec<(f64, f64)>,
    pub reference: Vec<(f64, f64)>,
    pub x_label: &'static str,
    pub y_label: &'static str,
}

/// Several labelled lines on one chart (the legend names them when there are more than two).
pub fn overlay_svg(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Line]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    use_embedded_font();
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let bounds = |f: fn(&(f64, f64)) -> f64| {
        let values = series.iter().flat_map(|(_, p, _)| p.iter().map(f));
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
        .map_err(|e| fail(&e))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| fail(&e))?;
    for (label, points, color) in series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
    }
    if series.len() > 2 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))
}

/// One finger's panel of a per-finger figure: its chart, time (s) along x.
pub type FingerChart<'a> = ChartContext<
    'a,
    SVGBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A figure of one panel per finger stacked over the episode's time `0..t_end`, each over `y`
/// with its finger's axis label `y_desc(finger)`; `panel` draws each panel's contents.
pub fn finger_panels(
    path: &Path,
    title: &str,
    t_end: f64,
    y: std::ops::Range<f64>,
    y_desc: impl Fn(usize) -> String,
    mut panel: impl FnMut(usize, &mut FingerChart<'_>) -> Result<(), String>,
) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    use_embedded_font();
    let root = SVGBackend::new(path, (900, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(|e| fail(&e))?;
    let fingers = inhand_frames::FINGERS;
    for (i, area) in root.split_evenly((fingers, 1)).iter().enumerate() {
        let last = i + 1 == fingers;
        let mut chart = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(if last { 36 } else { 16 })
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..t_end, y.clone())
            .map_err(|e| fail(&e))?;
        let x_desc = if last { "simulated time (s)" } else { "" };
        chart.configure_mesh().x_desc(x_desc).y_desc(y_desc(i)).draw().map_err(|e| fail(&e))?;
        panel(i, &mut chart)?;
    }
    root.present().map_err(|e| fail(&e))
}
