//! The latency histogram of `inhand bench latency`: each hop's one-way latency beside half of
//! each baseline's round trip (what one way costs there), on one axis.

use super::LoopSamples;
use inhand_recorder::{Line, overlay_svg};
use plotters::style::RGBColor;
use std::path::Path;

/// Bins of 0.5 µs up to the 99th percentile of everything shown (the tail is in the table).
pub fn histogram(
    path: &Path,
    samples: &LoopSamples,
    iceoryx2_rtt: &[u64],
    uds_rtt: &[u64],
    spin: bool,
) -> Result<(), String> {
    let half = |rtts: &[u64]| rtts.iter().map(|r| r / 2).collect::<Vec<u64>>();
    let series: [(&str, Vec<u64>, RGBColor); 5] = [
        ("sim → noise", samples.sim_to_noise.clone(), RGBColor(31, 119, 180)),
        ("noise → controller", samples.noise_to_controller.clone(), RGBColor(44, 160, 44)),
        ("controller → sim", samples.controller_to_sim.clone(), RGBColor(148, 103, 189)),
        ("iceoryx2 round trip / 2", half(iceoryx2_rtt), RGBColor(214, 39, 40)),
        ("unix socket round trip / 2", half(uds_rtt), RGBColor(255, 127, 14)),
    ];
    let mut all: Vec<u64> = series.iter().flat_map(|(_, s, _)| s.iter().copied()).collect();
    all.sort_unstable();
    let top_us = all.get(all.len() * 99 / 100).map_or(50.0, |&ns| ns as f64 / 1000.0).max(5.0);
    let bin_us = 0.5;
    let bins = (top_us / bin_us).ceil() as usize + 1;
    let fractions = |values: &[u64]| -> Vec<(f64, f64)> {
        let mut counts = vec![0usize; bins];
        for &ns in values {
            let k = ((ns as f64 / 1000.0) / bin_us) as usize;
            if k < bins {
                counts[k] += 1;
            }
        }
        let n = values.len().max(1) as f64;
        counts.iter().enumerate().map(|(k, &c)| (k as f64 * bin_us, c as f64 / n)).collect()
    };
    let lines: Vec<Line> =
        series.iter().map(|(name, values, colour)| (name.to_string(), fractions(values), *colour)).collect();
    let title = format!("one-way latency, {}", if spin { "busy-polling" } else { "blocking waits" });
    overlay_svg(path, &title, "µs (bins of 0.5 µs, up to the 99th percentile)", "fraction of samples", &lines)
}
