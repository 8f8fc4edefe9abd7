//! Tactel quantisation: the fingertip sphere covered by a grid of tactels of a given pitch, in
//! latitude bands (of the fingertip link's frame) each divided into as many tactels as fit.
//! A contact presses a patch of the skin; the sensed location is the force-weighted centre of
//! the tactels under the patch (weights of a Hertzian pressure profile), back on the surface;
//! a patch that covers no tactel centre reads the nearest tactel.

use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;

#[derive(Debug, Clone)]
pub struct TactelGrid {
    radius_m: f64,
    /// Per band: its polar angle and its tactels' unit directions.
    bands: Vec<(f64, Vec<Vector3<f64>>)>,
    band_height_rad: f64,
}

impl TactelGrid {
    /// A grid over a sphere of `radius_m` with tactels `pitch_m` apart along the surface.
    pub fn new(radius_m: f64, pitch_m: f64) -> Self {
        let n_bands = (PI * radius_m / pitch_m).round().max(1.0) as usize;
        let band_height_rad = PI / n_bands as f64;
        let bands = (0..n_bands)
            .map(|j| {
                let theta = (j as f64 + 0.5) * band_height_rad;
                let n = (2.0 * PI * radius_m * theta.sin() / pitch_m).round().max(1.0) as usize;
                let tactels = (0..n)
                    .map(|k| {
                        let phi = (k as f64 + 0.5) * 2.0 * PI / n as f64;
                        Vector3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
                    })
                    .collect();
                (theta, tactels)
            })
            .collect();
        Self { radius_m, bands, band_height_rad }
    }

    /// Every tactel centre, relative to the sphere's centre.
    #[cfg(test)]
    fn centres(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.bands.iter().flat_map(move |(_, tactels)| tactels.iter().map(move |u| u * self.radius_m))
    }

    /// The sensed location of a contact at `contact` (relative to the sphere's centre, in the
    /// grid's frame) pressing a patch of radius `patch_m`.
    pub fn sense(&self, contact: &Vector3<f64>, patch_m: f64) -> Vector3<f64> {
        let Some(direction) = contact.try_normalize(1e-12) else { return *contact };
        let theta = direction.z.clamp(-1.0, 1.0).acos();
        // The nearest tactel is in the contact's band or a neighbour; the patch reaches no further.
        let reach = patch_m / self.radius_m + self.band_height_rad;
        let mut weighted = Vector3::zeros();
        let mut total = 0.0;
        let mut nearest = (f64::INFINITY, direction);
        for (band_theta, tactels) in &self.bands {
            if (band_theta - theta).abs() > reach {
                continue;
            }
            for u in tactels {
                let distance = (u - direction).norm() * self.radius_m;
                if distance < nearest.0 {
                    nearest = (distance, *u);
                }
                if distance < patch_m {
                    let w = (1.0 - (distance / patch_m).powi(2)).sqrt();
                    weighted += u * w;
                    total += w;
                }
            }
        }
        let centre = if total > 0.0 { weighted.try_normalize(1e-12).unwrap_or(nearest.1) } else { nearest.1 };
        centre * self.radius_m
    }
}

/// Where a sensed location lies against the grid: `Some(index)` of the tactel it is the centre
/// of.
#[cfg(test)]
fn on_tactel(grid: &TactelGrid, location: &Vector3<f64>) -> Option<usize> {
    grid.centres().position(|c| (c - location).norm() < 1e-12)
}

/// A contact point in the palm frame, as the grid of the fingertip whose sphere is centred at
/// `centre` (palm frame) with the link's rotation `to_link` senses it.
pub fn sense_in_palm(
    grid: &TactelGrid,
    contact: &Point3<f64>,
    centre: &Point3<f64>,
    to_link: &nalgebra::UnitQuaternion<f64>,
    patch_m: f64,
) -> Point3<f64> {
    let local = to_link.inverse() * (contact - centre);
    centre + to_link * grid.sense(&local, patch_m)
}

#[cfg(test)]
mod tests {
    //! The grid has the pitch it was asked for; a small patch reads exactly a tactel centre,
    //! the nearest; a larger one reads a weighted centre on the surface, nearer the contact.
    use super::*;

    #[test]
    fn neighbouring_tactels_are_a_pitch_apart() {
        let grid = TactelGrid::new(0.01, 0.003);
        let centres: Vec<Vector3<f64>> = grid.centres().collect();
        assert!(centres.len() > 100 && centres.len() < 160, "{} tactels", centres.len());
        for c in &centres {
            let nearest = centres.iter().filter(|o| *o != c).map(|o| (o - c).norm()).fold(f64::INFINITY, f64::min);
            assert!((0.0015..0.0035).contains(&nearest), "nearest neighbour {nearest} m");
        }
    }

    #[test]
    fn with_a_small_patch_every_sensed_location_is_a_tactel_centre_the_nearest() {
        let grid = TactelGrid::new(0.01, 0.003);
        let mut seed = 3u64;
        for _ in 0..500 {
            let mut next = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let contact = Vector3::new(next(), next(), next()).normalize() * 0.01;
            let sensed = grid.sense(&contact, 0.0005);
            assert!(on_tactel(&grid, &sensed).is_some(), "{sensed} is on no tactel");
            let best = grid.centres().map(|c| (c - contact).norm()).fold(f64::INFINITY, f64::min);
            assert!(((sensed - contact).norm() - best).abs() < 1e-12);
            assert!(best < 0.003, "quantisation error {best}");
        }
    }

    #[test]
    fn a_patch_over_several_tactels_reads_their_weighted_centre_on_the_surface() {
        let grid = TactelGrid::new(0.01, 0.003);
        let contact = Vector3::new(0.3, -0.2, 0.9).normalize() * 0.01;
        let coarse = grid.sense(&contact, 0.0005);
        let patch = grid.sense(&contact, 0.004);
        assert!((patch.norm() - 0.01).abs() < 1e-12, "on the surface");
        assert!((patch - contact).norm() < (coarse - contact).norm(), "the weighted centre is nearer");
    }
}
