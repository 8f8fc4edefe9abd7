//! The primitives of the hand, the object and the arrows as triangles, in their own frame:
//! what the rasteriser draws. Curved surfaces are cut into enough facets that a 480-pixel
//! picture shows no corners worth the name.

use nalgebra::{Isometry3, Point3, Vector3};

/// A colour, 0–255 per channel.
pub type Rgb = [u8; 3];

/// Triangles of one colour.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub triangles: Vec<[Point3<f64>; 3]>,
}

/// Facets around a circle.
const SEGMENTS: usize = 20;
/// Bands from pole to pole of a sphere.
const RINGS: usize = 10;

impl Mesh {
    /// The mesh moved by `pose`.
    pub fn placed(&self, pose: &Isometry3<f64>) -> Mesh {
        Mesh { triangles: self.triangles.iter().map(|t| t.map(|p| pose * p)).collect() }
    }

    pub fn extend(&mut self, other: Mesh) {
        self.triangles.extend(other.triangles);
    }

    fn quad(&mut self, a: Point3<f64>, b: Point3<f64>, c: Point3<f64>, d: Point3<f64>) {
        self.triangles.push([a, b, c]);
        self.triangles.push([a, c, d]);
    }

    /// A box of full extents `size` about the origin.
    pub fn cuboid(size: [f64; 3]) -> Mesh {
        let h = Vector3::from(size) / 2.0;
        let corner = |sx: f64, sy: f64, sz: f64| Point3::new(sx * h.x, sy * h.y, sz * h.z);
        let mut mesh = Mesh::default();
        for axis in 0..3 {
            for side in [-1.0, 1.0] {
                // The face normal to `axis` at `side`: its four corners in order.
                let mut corners = [[0.0; 3]; 4];
                for (k, (u, v)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].into_iter().enumerate() {
                    corners[k][axis] = side;
                    corners[k][(axis + 1) % 3] = u;
                    corners[k][(axis + 2) % 3] = v;
                }
                let [a, b, c, d] = corners.map(|[x, y, z]| corner(x, y, z));
                mesh.quad(a, b, c, d);
            }
        }
        mesh
    }

    /// A sphere of `radius` about the origin.
    pub fn sphere(radius: f64) -> Mesh {
        Self::ellipsoid_cap(radius, 0.0, std::f64::consts::PI, 0.0)
    }

    /// The sphere's band between polar angles `from` and `to`, its centre moved `shift` along z.
    fn ellipsoid_cap(radius: f64, from: f64, to: f64, shift: f64) -> Mesh {
        let point = |ring: usize, segment: usize| {
            let polar = from + (to - from) * ring as f64 / RINGS as f64;
            let azimuth = std::f64::consts::TAU * segment as f64 / SEGMENTS as f64;
            Point3::new(
                radius * polar.sin() * azimuth.cos(),
                radius * polar.sin() * azimuth.sin(),
                shift + radius * polar.cos(),
            )
        };
        let mut mesh = Mesh::default();
        for ring in 0..RINGS {
            for segment in 0..SEGMENTS {
                let next = (segment + 1) % SEGMENTS;
                mesh.quad(point(ring, segment), point(ring + 1, segment), point(ring + 1, next), point(ring, next));
            }
        }
        mesh
    }

    /// A cylinder of `radius` and `length` along z, centred on the origin, with its caps.
    pub fn cylinder(radius: f64, length: f64) -> Mesh {
        Self::cone(radius, radius, length, true)
    }

    /// A frustum along z from `-length/2` (radius `bottom`) to `length/2` (radius `top`).
    pub fn cone(bottom: f64, top: f64, length: f64, caps: bool) -> Mesh {
        let at = |radius: f64, z: f64, segment: usize| {
            let azimuth = std::f64::consts::TAU * segment as f64 / SEGMENTS as f64;
            Point3::new(radius * azimuth.cos(), radius * azimuth.sin(), z)
        };
        let (z0, z1) = (-length / 2.0, length / 2.0);
        let mut mesh = Mesh::default();
        for segment in 0..SEGMENTS {
            let next = (segment + 1) % SEGMENTS;
            mesh.quad(at(bottom, z0, segment), at(bottom, z0, next), at(top, z1, next), at(top, z1, segment));
            if caps {
                mesh.triangles.push([Point3::new(0.0, 0.0, z0), at(bottom, z0, next), at(bottom, z0, segment)]);
                mesh.triangles.push([Point3::new(0.0, 0.0, z1), at(top, z1, segment), at(top, z1, next)]);
            }
        }
        mesh
    }

    /// A capsule: a cylinder of `length` along z with a hemisphere on each end.
    pub fn capsule(radius: f64, length: f64) -> Mesh {
        let half = std::f64::consts::FRAC_PI_2;
        let mut mesh = Self::cone(radius, radius, length, false);
        mesh.extend(Self::ellipsoid_cap(radius, 0.0, half, length / 2.0));
        mesh.extend(Self::ellipsoid_cap(radius, half, std::f64::consts::PI, -length / 2.0));
        mesh
    }

    /// An arrow from `tail` along `direction`, `length` long (none if either is degenerate).
    pub fn arrow(tail: &Point3<f64>, direction: &Vector3<f64>, length: f64, shaft_radius: f64) -> Option<Mesh> {
        let unit = direction.try_normalize(1e-12)?;
        if !(length.is_finite() && length > 1e-6) {
            return None;
        }
        let head = (0.3 * length).min(4.0 * shaft_radius);
        let rotation = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &unit)
            .unwrap_or_else(|| nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
        let along = |distance: f64| Isometry3::from_parts((tail.coords + unit * distance).into(), rotation);
        let shaft = length - head;
        let mut mesh = Self::cone(shaft_radius, shaft_radius, shaft, true).placed(&along(shaft / 2.0));
        mesh.extend(Self::cone(2.5 * shaft_radius, 0.0, head, true).placed(&along(shaft + head / 2.0)));
        Some(mesh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extent(mesh: &Mesh) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in mesh.triangles.iter().flatten() {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    #[test]
    fn each_primitive_fills_the_extent_it_is_given() {
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
        assert!(close(extent(&Mesh::cuboid([0.02, 0.04, 0.06])).1, [0.01, 0.02, 0.03]));
        assert!(close(extent(&Mesh::sphere(0.03)).1, [0.03, 0.03 * (std::f64::consts::PI / 2.0 - 0.0).sin(), 0.03]));
        assert!(close(
            extent(&Mesh::cylinder(0.02, 0.1)).1,
            [0.02, 0.02 * (std::f64::consts::TAU * 5.0 / 20.0).sin(), 0.05]
        ));
        let (lo, hi) = extent(&Mesh::capsule(0.01, 0.04));
        assert!((hi[2] - 0.03).abs() < 1e-9 && (lo[2] + 0.03).abs() < 1e-9);
        let arrow = Mesh::arrow(&Point3::origin(), &Vector3::x(), 0.05, 0.001).unwrap();
        let (lo, hi) = extent(&arrow);
        assert!(lo[0].abs() < 1e-9 && (hi[0] - 0.05).abs() < 1e-9, "{lo:?} {hi:?}");
        assert!(Mesh::arrow(&Point3::origin(), &Vector3::zeros(), 0.05, 0.001).is_none());
        assert!(Mesh::arrow(&Point3::origin(), &Vector3::x(), f64::NAN, 0.001).is_none());
    }
}
