//! Foxglove scene entities: the hand's collision shapes (locked to their link frames, sent
//! once), and per cycle the object as its true primitive, the contact points and the force
//! arrows. Everything the controller does not see (shape, true contacts, normals) is drawn
//! from the recording's ground truth and header; the export runs after the episode.

use crate::links::{LinkShape, LinkTree};
use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Pose, Quaternion, SceneEntity, SpherePrimitive, Timestamp,
    Vector3,
};
use inhand_frames::{FINGERS, GroundTruth, JointCommand, SimState};
use inhand_model::hand::palm_in_world;
use inhand_model::object::Shape;
use nalgebra as na;

/// Arrow length per newton of force.
pub const ARROW_M_PER_N: f64 = 0.02;
/// Length of the true-normal arrows.
pub const NORMAL_ARROW_M: f64 = 0.015;
const CONTACT_DOT_M: f64 = 0.004;

const HAND: Color = Color { r: 0.75, g: 0.72, b: 0.68, a: 0.6 };
const OBJECT: Color = Color { r: 0.35, g: 0.55, b: 0.85, a: 0.7 };
const SENSED: Color = Color { r: 0.1, g: 0.3, b: 1.0, a: 1.0 };
const PLANNED: Color = Color { r: 0.9, g: 0.1, b: 0.1, a: 1.0 };
const TRUE: Color = Color { r: 0.1, g: 0.7, b: 0.2, a: 1.0 };

pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

pub fn vector(v: &na::Vector3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
}

pub fn quaternion(q: &na::UnitQuaternion<f64>) -> Quaternion {
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

pub fn pose(iso: &na::Isometry3<f64>) -> Pose {
    Pose { position: Some(vector(&iso.translation.vector)), orientation: Some(quaternion(&iso.rotation)) }
}

fn size(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

/// Spheres, cylinders and boxes of one shape at `at` (a capsule is a cylinder and two spheres).
#[derive(Default)]
struct Primitives {
    spheres: Vec<SpherePrimitive>,
    cylinders: Vec<CylinderPrimitive>,
    cubes: Vec<CubePrimitive>,
}

impl Primitives {
    fn sphere(&mut self, at: &na::Isometry3<f64>, radius: f64, color: Color) {
        let d = 2.0 * radius;
        self.spheres.push(SpherePrimitive { pose: Some(pose(at)), size: size(d, d, d), color: Some(color) });
    }

    fn cylinder(&mut self, at: &na::Isometry3<f64>, radius: f64, length: f64, color: Color) {
        let d = 2.0 * radius;
        self.cylinders.push(CylinderPrimitive {
            pose: Some(pose(at)),
            size: size(d, d, length),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color),
        });
    }

    fn capsule(&mut self, at: &na::Isometry3<f64>, radius: f64, length: f64, color: Color) {
        self.cylinder(at, radius, length, color);
        for end in [-0.5, 0.5] {
            self.sphere(&(at * na::Translation3::new(0.0, 0.0, end * length)), radius, color);
        }
    }

    fn cube(&mut self, at: &na::Isometry3<f64>, s: [f64; 3], color: Color) {
        self.cubes.push(CubePrimitive { pose: Some(pose(at)), size: size(s[0], s[1], s[2]), color: Some(color) });
    }

    fn entity(self, id: String, frame_id: String, ns: u64, frame_locked: bool) -> SceneEntity {
        SceneEntity {
            timestamp: Some(timestamp(ns)),
            frame_id,
            id,
            frame_locked,
            spheres: self.spheres,
            cylinders: self.cylinders,
            cubes: self.cubes,
            ..Default::default()
        }
    }
}

/// The hand: one entity per link, locked to the link's frame, so it moves with the frame
/// transforms. Sent once; its lifetime is the recording's.
pub fn hand_entities(tree: &LinkTree) -> Vec<SceneEntity> {
    let mut by_link: Vec<(String, Primitives)> = Vec::new();
    for (link, at, shape) in &tree.shapes {
        let index = match by_link.iter().position(|(l, _)| l == link) {
            Some(i) => i,
            None => {
                by_link.push((link.clone(), Primitives::default()));
                by_link.len() - 1
            }
        };
        let p = &mut by_link[index].1;
        match *shape {
            LinkShape::Box { size_m } => p.cube(at, size_m, HAND),
            LinkShape::Sphere { radius_m } => p.sphere(at, radius_m, HAND),
            LinkShape::Cylinder { radius_m, length_m } => p.cylinder(at, radius_m, length_m, HAND),
            LinkShape::Capsule { radius_m, length_m } => p.capsule(at, radius_m, length_m, HAND),
        }
    }
    by_link.into_iter().map(|(link, p)| p.entity(format!("hand/{link}"), link, 0, true)).collect()
}

/// The object as its true primitive, in the frame `object` (the true pose).
pub fn object_entity(shape: &Shape, ns: u64) -> SceneEntity {
    let mut p = Primitives::default();
    let at = na::Isometry3::identity();
    match *shape {
        Shape::Sphere { radius_m } => p.sphere(&at, radius_m, OBJECT),
        Shape::Cylinder { radius_m, height_m } => p.cylinder(&at, radius_m, height_m, OBJECT),
        Shape::Capsule { radius_m, height_m } => p.capsule(&at, radius_m, height_m, OBJECT),
        Shape::Box { size_m } => p.cube(&at, size_m, OBJECT),
    }
    p.entity("object".into(), "object".into(), ns, true)
}

fn arrow(tail: &na::Point3<f64>, direction: &na::Vector3<f64>, length: f64, color: Color) -> Option<ArrowPrimitive> {
    let unit = direction.try_normalize(1e-12)?;
    if !(length.is_finite() && length > 1e-6) {
        return None;
    }
    let rotation = na::UnitQuaternion::rotation_between(&na::Vector3::x(), &unit)
        .unwrap_or_else(|| na::UnitQuaternion::from_axis_angle(&na::Vector3::z_axis(), std::f64::consts::PI));
    let head = (0.3 * length).min(0.004);
    Some(ArrowPrimitive {
        pose: Some(pose(&na::Isometry3::from_parts(na::Translation3::from(tail.coords), rotation))),
        shaft_length: length - head,
        shaft_diameter: 0.0012,
        head_length: head,
        head_diameter: 0.003,
        color: Some(color),
    })
}

/// This cycle's contacts, in the world frame: sensed (blue) and true (green) points; arrows for
/// the sensed force (its magnitude, drawn into the object along the true normal: the sensor
/// gives no direction), the planned force (towards the sensed contacts' centroid, the force
/// planner's direction before any opposition blend) and the true normal.
pub fn contact_entity(truth: &GroundTruth, sensed: &SimState, command: Option<&JointCommand>) -> SceneEntity {
    let mount = palm_in_world();
    let mut p = Primitives::default();
    let mut arrows = Vec::new();
    let sensed_world: [Option<na::Point3<f64>>; FINGERS] = std::array::from_fn(|i| {
        let tip = &sensed.fingertips[i];
        let point = na::Point3::from(tip.location_palm_m);
        (tip.in_contact != 0 && point.coords.iter().all(|v| v.is_finite())).then(|| mount * point)
    });
    let touching: Vec<&na::Point3<f64>> = sensed_world.iter().flatten().collect();
    let centroid = (touching.len() >= 2)
        .then(|| na::Point3::from(touching.iter().map(|p| p.coords).sum::<na::Vector3<f64>>() / touching.len() as f64));
    for i in 0..FINGERS {
        let truth_i = &truth.contacts[i];
        let normal = na::Vector3::from(truth_i.normal_world);
        if truth_i.in_contact != 0 {
            let point = na::Point3::from(truth_i.point_world_m);
            p.sphere(&na::Isometry3::from(na::Translation3::from(point.coords)), CONTACT_DOT_M / 2.0, TRUE);
            arrows.extend(arrow(&point, &normal, NORMAL_ARROW_M, TRUE));
        }
        if let Some(point) = sensed_world[i] {
            p.sphere(&na::Isometry3::from(na::Translation3::from(point.coords)), CONTACT_DOT_M / 2.0, SENSED);
            let force = sensed.fingertips[i].force_n;
            arrows.extend(arrow(&point, &(-normal), force * ARROW_M_PER_N, SENSED));
            if let (Some(command), Some(centroid)) = (command, centroid) {
                let planned = command.planned_force_n[i];
                arrows.extend(arrow(&point, &(centroid - point), planned * ARROW_M_PER_N, PLANNED));
            }
        }
    }
    let mut entity = p.entity("contacts".into(), "world".into(), truth.header.sim_time_ns, false);
    entity.arrows = arrows;
    entity
}
