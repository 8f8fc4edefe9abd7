//! The ablation's forest plot: each controller's success rate with its 95 % interval, the
//! paper's rate (filled) and the rate over all runs (hollow), the paper's own row last.

use super::AblationReport;
use crate::sweep::stats::Rate;
use inhand_recorder::use_embedded_font;
use plotters::prelude::*;
use std::path::Path;

const PAPERS_RATE: RGBColor = RGBColor(31, 119, 180);
const ALL_RUNS: RGBColor = RGBColor(214, 39, 40);

pub fn forest(report: &AblationReport, path: &Path) -> Result<(), String> {
    use_embedded_font();
    let mut rows: Vec<(String, Rate, Rate)> =
        report.rows.iter().map(|r| (r.variant.clone(), r.paper_rate, r.rate_all_runs)).collect();
    rows.push(("the paper (Vortex)".into(), report.paper, Rate::new(report.paper.successes, 200)));
    let n = rows.len();
    let root = SVGBackend::new(path, (860, 80 + 44 * n as u32)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption("success rate with 95 % interval (● paper's formula, ○ all runs)", ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(36)
        .y_label_area_size(200)
        .build_cartesian_2d(0.0..1.0, -0.5..n as f64 - 0.5)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("success rate")
        .y_labels(n)
        .y_label_formatter(&|y| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(n - 1 - k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .disable_y_mesh()
        .draw()
        .map_err(e)?;
    for (k, (_, paper, all)) in rows.iter().enumerate() {
        let y = (n - 1 - k) as f64;
        for (rate, offset, colour, filled) in [(paper, 0.12, PAPERS_RATE, true), (all, -0.12, ALL_RUNS, false)] {
            let (Some(r), Some([lo, hi])) = (rate.rate, rate.ci95) else { continue };
            let y = y + offset;
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(lo, y), (hi, y)], colour.stroke_width(2))))
                .map_err(e)?;
            let style = if filled { colour.filled() } else { colour.stroke_width(2) };
            chart.draw_series(std::iter::once(Circle::new((r, y), 5, style))).map_err(e)?;
        }
    }
    let line = PathElement::new(vec![(0.873, -0.5), (0.873, n as f64 - 0.5)], RGBColor(120, 120, 120).stroke_width(1));
    chart.draw_series(std::iter::once(line)).map_err(e)?;
    root.present().map_err(e)
}

/// The friction map: one panel per controller, a cell per (length, μ) coloured by its outcome
/// and labelled with the worst finger's force–normal angle over the cone's half-angle.
pub fn map(map: &super::map::FrictionMap, path: &Path) -> Result<(), String> {
    use_embedded_font();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let root = SVGBackend::new(path, (1200, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (nx, ny) = (map.frictions.len(), map.lengths_m.len());
    for (panel, preset) in root.split_evenly((1, 2)).iter().zip(["paper", "inhand"]) {
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{preset} controller: translate-y step, no noise"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(90)
            .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)
            .map_err(e)?;
        let frictions = map.frictions.clone();
        let lengths = map.lengths_m.clone();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx)
            .y_labels(ny)
            .x_desc("contact friction μ")
            .y_desc("cylinder length (cm) → finger spread 22 … 34 mm")
            .x_label_formatter(&|x| label_at(*x, &frictions, |v| format!("{v}")))
            .y_label_formatter(&|y| label_at(*y, &lengths, |v| format!("{:.1}", v * 100.0)))
            .draw()
            .map_err(e)?;
        for cell in map.cells.iter().filter(|c| c.preset == preset) {
            let x = map.frictions.iter().position(|f| *f == cell.friction).unwrap_or(0) as f64;
            let y = map.lengths_m.iter().position(|l| *l == cell.length_m).unwrap_or(0) as f64;
            let colour = outcome_colour(&cell.outcome);
            let rect = Rectangle::new([(x - 0.48, y - 0.48), (x + 0.48, y + 0.48)], colour.filled());
            chart.draw_series(std::iter::once(rect)).map_err(e)?;
            let angle = cell.worst_angle_deg.map_or_else(|| "–".into(), |a| format!("{a:.0}°"));
            let text = format!("{angle} / {:.0}°", cell.cone_half_angle_deg);
            let style = ("sans-serif", 12).into_font().color(&WHITE);
            chart.draw_series(std::iter::once(Text::new(text, (x - 0.4, y + 0.1), style.clone()))).map_err(e)?;
            let name = match cell.outcome.as_str() {
                "finger_collision" => "collision",
                "object_lost" => "object lost",
                "surface_change" => "surface change",
                other => other,
            }
            .to_string();
            chart.draw_series(std::iter::once(Text::new(name, (x - 0.4, y - 0.15), style))).map_err(e)?;
        }
    }
    root.present().map_err(e)
}

fn label_at(v: f64, values: &[f64], show: impl Fn(f64) -> String) -> String {
    let k = v.round();
    if (v - k).abs() < 1e-6 && k >= 0.0 {
        values.get(k as usize).map(|x| show(*x)).unwrap_or_default()
    } else {
        String::new()
    }
}

fn outcome_colour(outcome: &str) -> RGBColor {
    match outcome {
        "success" => RGBColor(46, 139, 87),
        "grasp" => RGBColor(150, 150, 150),
        "finger_collision" => RGBColor(220, 60, 50),
        "surface_change" => RGBColor(240, 160, 40),
        "object_lost" => RGBColor(120, 70, 160),
        "inaccurate" => RGBColor(100, 160, 220),
        _ => RGBColor(60, 60, 60),
    }
}
