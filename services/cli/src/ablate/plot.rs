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
            if (y - k).abs() < 1e-6 && k >= 0.0 { labels.get(n - 1 - k as usize).cloned().unwrap_or_default() } else { String::new() }
        })
        .disable_y_mesh()
        .draw()
        .map_err(e)?;
    for (k, (_, paper, all)) in rows.iter().enumerate() {
        let y = (n - 1 - k) as f64;
        for (rate, offset, colour, filled) in [(paper, 0.12, PAPERS_RATE, true), (all, -0.12, ALL_RUNS, false)] {
            let (Some(r), Some([lo, hi])) = (rate.rate, rate.ci95) else { continue };
            let y = y + offset;
            chart.draw_series(std::iter::once(PathElement::new(vec![(lo, y), (hi, y)], colour.stroke_width(2)))).map_err(e)?;
            let style = if filled { colour.filled() } else { colour.stroke_width(2) };
            chart.draw_series(std::iter::once(Circle::new((r, y), 5, style))).map_err(e)?;
        }
    }
    let line = PathElement::new(vec![(0.873, -0.5), (0.873, n as f64 - 0.5)], RGBColor(120, 120, 120).stroke_width(1));
    chart.draw_series(std::iter::once(line)).map_err(e)?;
    root.present().map_err(e)
}
