//! The object benchmark's figures: the success map (every object at its mass, log axis, and
//! friction: a filled circle when it succeeded, a cross when it failed; one panel per
//! configuration) and the hold's sag along the contact normals against mass.

use super::{GRIPPABLE_FRICTION, ObjectRow, ObjectsReport, Result1, sag_ratio};
use inhand_recorder::use_embedded_font;
use plotters::prelude::*;
use std::path::Path;

const HELD: RGBColor = RGBColor(44, 160, 44);
const FAILED: RGBColor = RGBColor(214, 39, 40);

pub fn success_map(report: &ObjectsReport, path: &Path) -> Result<(), String> {
    use_embedded_font();
    type Pick = fn(&ObjectRow) -> Option<&Result1>;
    let mut panels: Vec<(String, Pick)> = vec![(report.rates.config.clone(), |r| Some(&r.result))];
    if let Some(compare) = &report.compare_rates {
        panels.push((compare.config.clone(), |r| r.compare.as_ref()));
    }
    let root = SVGBackend::new(path, (560 * panels.len() as u32, 460)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    for (area, (name, pick)) in root.split_evenly((1, panels.len())).iter().zip(&panels) {
        let rows: Vec<(&ObjectRow, &Result1)> = report.objects.iter().filter_map(|r| Some((r, pick(r)?))).collect();
        let held = rows.iter().filter(|(_, r)| r.success).count();
        let caption = format!("{name}: {held}/{} held, gravity {}", rows.len(), report.gravity);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            // Named ticks: plotters' own on this log range label 100 twice.
            .build_cartesian_2d(
                (10.0..300.0f64).log_scale().with_key_points(vec![10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 300.0]),
                0.25..1.25f64,
            )
            .map_err(e)?;
        chart.configure_mesh().x_desc("mass (g)").y_desc("friction μ").draw().map_err(e)?;
        let limit = PathElement::new(vec![(10.0, GRIPPABLE_FRICTION), (300.0, GRIPPABLE_FRICTION)], BLACK.mix(0.3));
        chart.draw_series(std::iter::once(limit)).map_err(e)?;
        for (row, result) in rows {
            let at = (row.draw.mass_kg * 1000.0, row.draw.friction);
            if result.success {
                chart.draw_series(std::iter::once(Circle::new(at, 4, HELD.filled()))).map_err(e)?;
            } else {
                chart.draw_series(std::iter::once(Cross::new(at, 5, FAILED.stroke_width(2)))).map_err(e)?;
            }
        }
    }
    root.present().map_err(e)
}

/// The bound the hold's sag is held to, as a share of the translation's scale.
pub const SAG_BOUND: f64 = 0.05;

const COMPARED: RGBColor = RGBColor(31, 119, 180);

/// Each held object's |sag| along the contact normals (share of 5 mm, log axis) against its
/// mass; one series per configuration, the bound as a line.
pub fn sag_against_mass(report: &ObjectsReport, path: &Path) -> Result<(), String> {
    use_embedded_font();
    type Pick = fn(&ObjectRow) -> Option<&Result1>;
    let mut series: Vec<(String, Pick, RGBColor)> = vec![(report.rates.config.clone(), |r| Some(&r.result), HELD)];
    if let Some(compare) = &report.compare_rates {
        series.push((compare.config.clone(), |r| r.compare.as_ref(), COMPARED));
    }
    let root = SVGBackend::new(path, (640, 460)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("sag along the contact normals while held, gravity {}", report.gravity), ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(
            (10.0..300.0f64).log_scale().with_key_points(vec![10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 300.0]),
            (1e-4..1.0f64).log_scale(),
        )
        .map_err(e)?;
    chart.configure_mesh().x_desc("mass (g)").y_desc("|sag| / 5 mm").draw().map_err(e)?;
    let bound = PathElement::new(vec![(10.0, SAG_BOUND), (300.0, SAG_BOUND)], BLACK.mix(0.4));
    chart.draw_series(std::iter::once(bound)).map_err(e)?.label(format!("bound {SAG_BOUND}"));
    for (name, pick, colour) in series {
        let points: Vec<(f64, f64)> = report
            .objects
            .iter()
            .filter_map(|r| Some((r.draw.mass_kg * 1000.0, sag_ratio(pick(r)?)?.max(1e-4))))
            .collect();
        chart
            .draw_series(points.into_iter().map(|at| Circle::new(at, 3, colour.filled())))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
    }
    chart.configure_series_labels().border_style(BLACK.mix(0.3)).background_style(WHITE).draw().map_err(e)?;
    root.present().map_err(e)
}
