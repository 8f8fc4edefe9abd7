//! A z-buffered triangle rasteriser on the CPU: a pinhole camera, flat shading from one light,
//! and supersampling (each pixel the mean of `SUPERSAMPLE²` samples) so edges are smooth.
//! Deterministic: the same scene gives the same bytes on every machine.

use crate::mesh::{Mesh, Rgb};
use nalgebra::{Point3, Vector3};

/// Samples per pixel along each axis.
const SUPERSAMPLE: usize = 2;

/// A pinhole camera looking from `eye` at `target`, `up` pointing up in the picture.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub eye: Point3<f64>,
    pub target: Point3<f64>,
    pub up: Vector3<f64>,
    /// The vertical field of view.
    pub fov_rad: f64,
}

impl Camera {
    /// The camera's axes: right, up and forward (into the picture), in the world.
    fn axes(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(&self.up).normalize();
        (right, right.cross(&forward), forward)
    }
}

/// A picture being drawn: colour and depth per sample.
pub struct Canvas {
    width: usize,
    height: usize,
    colour: Vec<Rgb>,
    /// 1/depth of the nearest surface drawn at each sample (0: nothing yet).
    inverse_depth: Vec<f64>,
    /// The same for what is drawn over the solids ([`Canvas::draw_over`]).
    inverse_depth_over: Vec<f64>,
    camera: Camera,
    axes: (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    /// Pixels per unit of the image plane at distance 1.
    focal: f64,
    light: Vector3<f64>,
}

impl Canvas {
    /// A `width` × `height` picture from `camera`, filled with a vertical gradient.
    pub fn new(width: usize, height: usize, camera: Camera) -> Self {
        let (w, h) = (width * SUPERSAMPLE, height * SUPERSAMPLE);
        let colour = (0..w * h)
            .map(|i| {
                let t = (i / w) as f64 / h as f64;
                let shade = |top: f64, bottom: f64| (top + (bottom - top) * t) as u8;
                [shade(250.0, 214.0), shade(251.0, 220.0), shade(253.0, 230.0)]
            })
            .collect();
        let axes = camera.axes();
        let focal = h as f64 / 2.0 / (camera.fov_rad / 2.0).tan();
        // The light comes from over the camera's left shoulder.
        let light = (-axes.2 + 0.5 * axes.1 - 0.4 * axes.0).normalize();
        Self {
            width: w,
            height: h,
            colour,
            inverse_depth: vec![0.0; w * h],
            inverse_depth_over: vec![0.0; w * h],
            camera,
            axes,
            focal,
            light,
        }
    }

    /// Where a world point lands: (column, row, depth) in samples; `None` behind the camera.
    fn project(&self, p: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let (right, up, forward) = self.axes;
        let v = p - self.camera.eye;
        let depth = v.dot(&forward);
        if depth.is_nan() || depth <= 1e-3 {
            return None;
        }
        let x = self.width as f64 / 2.0 + self.focal * v.dot(&right) / depth;
        let y = self.height as f64 / 2.0 - self.focal * v.dot(&up) / depth;
        Some((x, y, depth))
    }

    /// Draws every triangle of `mesh` in `colour`, shaded by its facing to the light.
    pub fn draw(&mut self, mesh: &Mesh, colour: Rgb) {
        for triangle in &mesh.triangles {
            self.triangle(triangle, colour, false);
        }
    }

    /// Draws `mesh` over everything drawn with [`Canvas::draw`], hidden only by what else is
    /// drawn over.
    pub fn draw_over(&mut self, mesh: &Mesh, colour: Rgb) {
        for triangle in &mesh.triangles {
            self.triangle(triangle, colour, true);
        }
    }

    fn triangle(&mut self, t: &[Point3<f64>; 3], colour: Rgb, over: bool) {
        let normal = (t[1] - t[0]).cross(&(t[2] - t[0]));
        let Some(normal) = normal.try_normalize(1e-18) else { return };
        // Two-sided: a facet lit from behind is lit as if facing the light.
        let lit = 0.35 + 0.65 * normal.dot(&self.light).abs();
        let shaded = colour.map(|c| (c as f64 * lit).min(255.0) as u8);
        let (Some(a), Some(b), Some(c)) = (self.project(&t[0]), self.project(&t[1]), self.project(&t[2])) else {
            return;
        };
        let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
        if area.abs() < 1e-12 {
            return;
        }
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
        let (x0, x1) =
            (clamp(a.0.min(b.0).min(c.0).floor(), self.width), clamp(a.0.max(b.0).max(c.0).ceil(), self.width));
        let (y0, y1) =
            (clamp(a.1.min(b.1).min(c.1).floor(), self.height), clamp(a.1.max(b.1).max(c.1).ceil(), self.height));
        let edge =
            |p: (f64, f64, f64), q: (f64, f64, f64), x: f64, y: f64| (q.0 - p.0) * (y - p.1) - (q.1 - p.1) * (x - p.0);
        for row in y0..y1 {
            let y = row as f64 + 0.5;
            for column in x0..x1 {
                let x = column as f64 + 0.5;
                let (wa, wb, wc) = (edge(b, c, x, y) / area, edge(c, a, x, y) / area, edge(a, b, x, y) / area);
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                // 1/depth is linear on the screen.
                let inverse = wa / a.2 + wb / b.2 + wc / c.2;
                let k = row * self.width + column;
                let depth = if over { &mut self.inverse_depth_over } else { &mut self.inverse_depth };
                if inverse > depth[k] {
                    depth[k] = inverse;
                    self.colour[k] = shaded;
                }
            }
        }
    }

    /// The picture: `height` rows of `width` RGB pixels, each the mean of its samples.
    pub fn into_rgb(self) -> Vec<u8> {
        let (w, h) = (self.width / SUPERSAMPLE, self.height / SUPERSAMPLE);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for row in 0..h {
            for column in 0..w {
                let mut sum = [0u32; 3];
                for dy in 0..SUPERSAMPLE {
                    for dx in 0..SUPERSAMPLE {
                        let sample = self.colour[(row * SUPERSAMPLE + dy) * self.width + column * SUPERSAMPLE + dx];
                        for k in 0..3 {
                            sum[k] += sample[k] as u32;
                        }
                    }
                }
                rgb.extend(sum.map(|s| (s / (SUPERSAMPLE * SUPERSAMPLE) as u32) as u8));
            }
        }
        rgb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nearer_surface_hides_a_farther_one_whatever_the_order_drawn() {
        let camera =
            Camera { eye: Point3::new(0.0, 0.0, 1.0), target: Point3::origin(), up: Vector3::y(), fov_rad: 0.5 };
        let near = Mesh::cuboid([0.1, 0.1, 0.01]).placed(&nalgebra::Isometry3::translation(0.0, 0.0, 0.2));
        let far = Mesh::cuboid([0.3, 0.3, 0.01]);
        let centre = |first: (&Mesh, Rgb), second: (&Mesh, Rgb)| {
            let mut canvas = Canvas::new(40, 40, camera);
            canvas.draw(first.0, first.1);
            canvas.draw(second.0, second.1);
            let rgb = canvas.into_rgb();
            let k = (20 * 40 + 20) * 3;
            [rgb[k], rgb[k + 1], rgb[k + 2]]
        };
        let (red, blue) = ([200, 0, 0], [0, 0, 200]);
        let a = centre((&near, red), (&far, blue));
        let b = centre((&far, blue), (&near, red));
        assert_eq!(a, b);
        assert!(a[0] > 0 && a[2] == 0, "the near red box is in front: {a:?}");
    }
}
