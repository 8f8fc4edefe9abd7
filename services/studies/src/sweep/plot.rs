//! The sweep's plots, like the paper's Fig. 10–12: the outcome of every run per level
//! (stacked bars), and the final error's mean and variance per level.

use super::SweepReport;
use super::stats::FailureCounts;
use inhand_recorder::use_embedded_font;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type PlotResult = Result<(), (PathBuf, String)>;

/// Bar colours: success first, then the failure classes in their order, then runs that
/// finished without a failure but above the 0.2 error bound.
const SUCCESS: RGBColor = RGBColor(46, 139, 87);
const CLASSES: [RGBColor; 6] = [
    RGBColor(150, 150, 150),
    RGBColor(220, 60, 50),
    RGBColor(240, 160, 40),
    RGBColor(120, 70, 160),
    RGBColor(60, 60, 60),
    RGBColor(0, 0, 0),
];
const INACCURATE: RGBColor = RGBColor(100, 160, 220);

pub fn write_all(report: &SweepReport, dir: &Path) -> PlotResult {
    use_embedded_font();
    outcomes(report, &dir.join("outcomes.svg"))?;
    let mean: Vec<(f64, f64)> =
        report.levels.iter().filter_map(|l| l.final_error_mean.map(|m| (report.exp.swept_value(l), m))).collect();
    let var: Vec<(f64, f64)> =
        report.levels.iter().filter_map(|l| l.final_error_var.map(|v| (report.exp.swept_value(l), v))).collect();
    let title = |what: &str| format!("{}: {what} of the final error ratio", report.exp.name());
    line(&dir.join("error_mean.svg"), &title("mean"), report.exp.swept_label(), "mean final error ratio", &mean, 0.2)?;
    line(&dir.join("error_variance.svg"), &title("variance"), report.exp.swept_label(), "variance", &var, 0.0)
}

fn outcomes(report: &SweepReport, path: &Path) -> PlotResult {
    let fail = |e: String| (path.to_path_buf(), e);
    let root = SVGBackend::new(path, (820, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let runs = report.levels.iter().map(|l| l.runs).max().unwrap_or(1).max(1) as f64;
    let n = report.levels.len().max(1);
    let title = format!("{}: outcome of each run per noise level", report.exp.name());
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .margin_right(160)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..runs)
        .map_err(|e| fail(e.to_string()))?;
    let labels: Vec<String> = report.levels.iter().map(|l| format!("{:.1}", report.exp.swept_value(l))).collect();
    chart
        .configure_mesh()
        .x_desc(report.exp.swept_label())
        .y_desc("runs")
        .x_labels(n)
        .x_label_formatter(&|x| {
            let on_a_bar = (x - x.round()).abs() < 1e-6 && *x >= 0.0;
            if on_a_bar { labels.get(x.round() as usize).cloned().unwrap_or_default() } else { String::new() }
        })
        .disable_x_mesh()
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    let mut legend: Vec<(&str, RGBColor)> = vec![("success", SUCCESS)];
    for (i, level) in report.levels.iter().enumerate() {
        let mut segments = vec![(level.successes, SUCCESS)];
        for ((_, count), colour) in level.failures.by_class().into_iter().zip(CLASSES) {
            segments.push((count, colour));
        }
        segments.push((level.inaccurate, INACCURATE));
        let mut bottom = 0.0;
        for (count, colour) in segments {
            let top = bottom + count as f64;
            if count > 0 {
                let bar = Rectangle::new([(i as f64 - 0.35, bottom), (i as f64 + 0.35, top)], colour.filled());
                chart.draw_series(std::iter::once(bar)).map_err(|e| fail(e.to_string()))?;
            }
            bottom = top;
        }
    }
    let classes = FailureCounts::over(&report.levels);
    for ((name, count), colour) in classes.by_class().into_iter().zip(CLASSES) {
        if count > 0 {
            legend.push((name, colour));
        }
    }
    if report.levels.iter().any(|l| l.inaccurate > 0) {
        legend.push(("error above 0.2", INACCURATE));
    }
    // The legend sits in the right margin, outside the bars.
    let x = 820 - 150;
    for (k, (name, colour)) in legend.into_iter().enumerate() {
        let y = 60 + 22 * k as i32;
        root.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], colour.filled())).map_err(|e| fail(e.to_string()))?;
        root.draw(&Text::new(name, (x + 20, y), ("sans-serif", 14))).map_err(|e| fail(e.to_string()))?;
    }
    root.present().map_err(|e| fail(e.to_string()))
}

/// A line with points; `bound` > 0 draws that horizontal line dashed (the 0.2 error bound).
fn line(path: &Path, title: &str, x_label: &str, y_label: &str, points: &[(f64, f64)], bound: f64) -> PlotResult {
    let fail = |e: String| (path.to_path_buf(), e);
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let x_max = points.iter().map(|p| p.0).fold(1.0, f64::max) * 1.05;
    let y_max = points.iter().map(|p| p.1).fold(bound, f64::max).max(1e-6) * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(|e| fail(e.to_string()))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| fail(e.to_string()))?;
    chart
        .draw_series(LineSeries::new(points.iter().copied(), BLUE.stroke_width(2)))
        .map_err(|e| fail(e.to_string()))?;
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, BLUE.filled()))).map_err(|e| fail(e.to_string()))?;
    if bound > 0.0 {
        let dashes = (0..40).map(|k| {
            let x0 = x_max * k as f64 / 40.0;
            PathElement::new(vec![(x0, bound), (x0 + x_max / 80.0, bound)], RED.stroke_width(1))
        });
        chart.draw_series(dashes).map_err(|e| fail(e.to_string()))?;
    }
    root.present().map_err(|e| fail(e.to_string()))
}
