//! Pictures of a run, drawn from what the simulator knows (the episode log's records, or the
//! Gymnasium environment's frames): the hand's collision shapes at its joint angles, the
//! object's true primitive at its true pose, and per fingertip the true contact point (green)
//! with its normal, the sensed contact point (blue) with an arrow for the sensed force, and an
//! arrow for the planned force (red) — the colours of `inhand export mcap`. Everything is
//! drawn on the CPU with a fixed camera, so a picture is the same on every engine and machine
//! and needs no display or GPU. [`video`] writes them as a GIF or a PNG.

pub mod links;
pub mod mesh;
pub mod raster;
pub mod video;

use inhand_frames::{FINGERS, GroundTruth, JOINTS, JointCommand, SimState};
use inhand_model::hand::palm_in_world;
use inhand_model::object::Shape;
use links::{LinkShape, LinkTree};
use mesh::{Mesh, Rgb};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use raster::{Camera, Canvas};

/// A picture's default size: Gymnasium's usual 4:3.
pub const WIDTH: usize = 480;
pub const HEIGHT: usize = 360;

/// Arrow length per newton of force (as in the MCAP export).
pub const ARROW_M_PER_N: f64 = 0.02;
/// Length of the true-normal arrows.
pub const NORMAL_ARROW_M: f64 = 0.015;
const CONTACT_DOT_M: f64 = 0.004;
const SHAFT_RADIUS_M: f64 = 0.0006;

const HAND: Rgb = [196, 188, 176];
const OBJECT: Rgb = [222, 140, 64];
const SENSED: Rgb = [26, 77, 255];
const PLANNED: Rgb = [230, 26, 26];
const TRUE: Rgb = [26, 178, 51];

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PictureError {
    #[error("the hand model: {0}")]
    Hand(String),
    #[error("a picture of {width} × {height} pixels: each side must be 16–4096")]
    Size { width: usize, height: usize },
}

/// What one picture shows: the state the simulator published, its ground truth, and the
/// command that answered it (none for the episode's last state).
#[derive(Debug, Clone, Copy)]
pub struct Moment<'a> {
    pub state: &'a SimState,
    pub truth: &'a GroundTruth,
    pub command: Option<&'a JointCommand>,
}

/// Draws pictures of one episode's hand and object.
pub struct Painter {
    tree: LinkTree,
    /// Each hand shape's mesh in its link's frame, with the link's name.
    hand: Vec<(String, Mesh)>,
    object: Mesh,
    camera: Camera,
    width: usize,
    height: usize,
}

impl Painter {
    /// A painter of `object` (its true shape, from the episode) at `width` × `height` pixels.
    pub fn new(object: &Shape, width: usize, height: usize) -> Result<Self, PictureError> {
        if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
            return Err(PictureError::Size { width, height });
        }
        let tree = LinkTree::shadow().map_err(PictureError::Hand)?;
        let hand = tree
            .shapes
            .iter()
            .map(|(link, at, shape)| {
                let mesh = match *shape {
                    LinkShape::Box { size_m } => Mesh::cuboid(size_m),
                    LinkShape::Sphere { radius_m } => Mesh::sphere(radius_m),
                    LinkShape::Cylinder { radius_m, length_m } => Mesh::cylinder(radius_m, length_m),
                    LinkShape::Capsule { radius_m, length_m } => Mesh::capsule(radius_m, length_m),
                };
                (link.clone(), mesh.placed(at))
            })
            .collect();
        let object = match *object {
            Shape::Sphere { radius_m } => Mesh::sphere(radius_m),
            Shape::Cylinder { radius_m, height_m } => Mesh::cylinder(radius_m, height_m),
            Shape::Capsule { radius_m, height_m } => Mesh::capsule(radius_m, height_m),
            Shape::Box { size_m } => Mesh::cuboid(size_m),
        };
        Ok(Self { tree, hand, object, camera: camera(), width, height })
    }

    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The picture of `moment`: `height` rows of `width` RGB pixels.
    pub fn paint(&self, moment: Moment) -> Vec<u8> {
        let mut canvas = Canvas::new(self.width, self.height, self.camera);
        let world_from_palm = palm_in_world();
        let joints: [f64; JOINTS] = moment.state.joint_angles_rad;
        let poses = self.tree.poses(&joints);
        for (link, mesh) in &self.hand {
            if let Some((_, pose)) = poses.iter().find(|(l, _)| l == link) {
                canvas.draw(&mesh.placed(&(world_from_palm * pose)), HAND);
            }
        }
        if let Some(pose) = isometry(&moment.truth.object_pose_world) {
            canvas.draw(&self.object.placed(&pose), OBJECT);
        }
        // The contacts lie on surfaces and the force arrows run into the object: they are
        // drawn over the solids, as if the hand and the object were glass.
        for (mesh, colour) in contacts(moment, &world_from_palm) {
            canvas.draw_over(&mesh, colour);
        }
        canvas.into_rgb()
    }
}

/// The camera every picture is taken with: 0.23 m from the grasp's centre (the world's
/// origin), on the palm's side of the object and off along the fingers' spread, so that the
/// thumb and the fingers, their contacts and arrows show on either side of the object.
fn camera() -> Camera {
    let world_from_palm = palm_in_world();
    let palm_normal: Vector3<f64> = world_from_palm.rotation * Vector3::z();
    let spread: Vector3<f64> = Vector3::z();
    let view = (spread * 0.8 + palm_normal * 0.6).normalize();
    // A little towards the palm, so that the palm and the fingertips both fit.
    let target = Point3::from(world_from_palm.translation.vector * 0.3);
    Camera { eye: target + view * 0.23, target, up: -Vector3::x(), fov_rad: 0.75 }
}

fn isometry(pose: &inhand_frames::Pose) -> Option<Isometry3<f64>> {
    let [x, y, z, w] = pose.orientation_xyzw;
    let finite = pose.position_m.iter().chain(&pose.orientation_xyzw).all(|v| v.is_finite());
    let q = nalgebra::Quaternion::new(w, x, y, z);
    (finite && q.norm() > 1e-9).then(|| {
        Isometry3::from_parts(Translation3::from(Vector3::from(pose.position_m)), UnitQuaternion::from_quaternion(q))
    })
}

/// The contact dots and force arrows of `moment`, in the world.
fn contacts(moment: Moment, world_from_palm: &Isometry3<f64>) -> Vec<(Mesh, Rgb)> {
    let mut drawn = Vec::new();
    let dot = |p: &Point3<f64>| Mesh::sphere(CONTACT_DOT_M / 2.0).placed(&Isometry3::translation(p.x, p.y, p.z));
    let sensed: [Option<Point3<f64>>; FINGERS] = std::array::from_fn(|i| {
        let tip = &moment.state.fingertips[i];
        let point = Point3::from(tip.location_palm_m);
        (tip.in_contact != 0 && point.coords.iter().all(|v| v.is_finite())).then(|| world_from_palm * point)
    });
    let touching: Vec<&Point3<f64>> = sensed.iter().flatten().collect();
    let centroid = (touching.len() >= 2)
        .then(|| Point3::from(touching.iter().map(|p| p.coords).sum::<Vector3<f64>>() / touching.len() as f64));
    for i in 0..FINGERS {
        let truth = &moment.truth.contacts[i];
        let normal = Vector3::from(truth.normal_world);
        if truth.in_contact != 0 {
            let point = Point3::from(truth.point_world_m);
            drawn.push((dot(&point), TRUE));
            drawn.extend(Mesh::arrow(&point, &normal, NORMAL_ARROW_M, SHAFT_RADIUS_M).map(|m| (m, TRUE)));
        }
        if let Some(point) = sensed[i] {
            drawn.push((dot(&point), SENSED));
            let force = moment.state.fingertips[i].force_n * ARROW_M_PER_N;
            drawn.extend(Mesh::arrow(&point, &(-normal), force, SHAFT_RADIUS_M).map(|m| (m, SENSED)));
            if let (Some(command), Some(centroid)) = (moment.command, centroid) {
                let planned = command.planned_force_n[i] * ARROW_M_PER_N;
                drawn.extend(Mesh::arrow(&point, &(centroid - point), planned, SHAFT_RADIUS_M).map(|m| (m, PLANNED)));
            }
        }
    }
    drawn
}
