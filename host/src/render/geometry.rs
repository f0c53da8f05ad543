//! What a scene looks like: the table, the fixtures, the arm and the fingers
//! as boxes ([`Cuboid`]s, drawn flat-shaded as triangles or covered with
//! Gaussians), and the object as one splat per particle, coloured by a
//! checker laid on its rest shape so its deformation shows.

use glam::{Affine3A, Quat, Vec3};

use super::raster::{Splat, Triangle};
use crate::episode::scene::Scene;
use crate::robot::controller::TOOL_OFFSET;
use crate::sim::body::Body;
use crate::task::spec::{Look, TaskSpec};

const TABLE_COLOUR: [f32; 3] = [0.62, 0.55, 0.47];
const TABLE_THICKNESS: f32 = 0.04;
const FIXTURE_COLOUR: [f32; 3] = [0.25, 0.45, 0.75];
const ARM_COLOUR: [f32; 3] = [0.88, 0.88, 0.86];
const FINGER_COLOUR: [f32; 3] = [0.2, 0.2, 0.22];
/// Half thickness of a drawn arm link (metres).
const LINK_HALF_WIDTH: f32 = 0.035;
/// Half thickness of the palm (metres).
const PALM_HALF_THICKNESS: f32 = 0.01;

/// What a box is made of, for the renderers that texture it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// The table top.
    Table,
    /// A fixture (clip, container).
    Fixture,
    /// An arm link or the hand.
    Arm,
    /// A finger or the palm.
    Finger,
}

impl Surface {
    /// Its flat colour, linear RGB in [0, 1].
    pub fn colour(self) -> [f32; 3] {
        match self {
            Self::Table => TABLE_COLOUR,
            Self::Fixture => FIXTURE_COLOUR,
            Self::Arm => ARM_COLOUR,
            Self::Finger => FINGER_COLOUR,
        }
    }
}

/// A box: centre, unit axes (right-handed), half extents and what it is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Centre, in the world.
    pub centre: Vec3,
    /// Unit axes, right-handed.
    pub axes: [Vec3; 3],
    /// Half extents along the axes.
    pub half: Vec3,
    /// What it is made of (and so its colour).
    pub surface: Surface,
}

impl Cuboid {
    fn new(centre: Vec3, axes: [Vec3; 3], half: Vec3, surface: Surface) -> Self {
        Self {
            centre,
            axes,
            half,
            surface,
        }
    }

    fn rotated(translation: Vec3, rotation: Quat, half: Vec3, surface: Surface) -> Self {
        let axes = [rotation * Vec3::X, rotation * Vec3::Y, rotation * Vec3::Z];
        Self::new(translation, axes, half, surface)
    }

    /// A box of square section from `a` to `b`; none when they meet.
    fn segment(a: Vec3, b: Vec3, half_width: f32, surface: Surface) -> Option<Self> {
        let along = b - a;
        let length = along.length();
        if length < 1e-4 {
            return None;
        }
        let axis = along / length;
        let (e0, e1) = axis.any_orthonormal_pair();
        Some(Self::new(
            0.5 * (a + b),
            [e0, e1, axis],
            Vec3::new(half_width, half_width, 0.5 * length),
            surface,
        ))
    }

    /// The box moved by `transform` (rigid).
    pub fn transformed(&self, transform: &Affine3A) -> Self {
        Self {
            centre: transform.transform_point3(self.centre),
            axes: self.axes.map(|a| transform.transform_vector3(a)),
            ..*self
        }
    }

    /// Its twelve triangles, faces pointing outwards.
    pub fn triangles(&self, out: &mut Vec<Triangle>) {
        let colour = self.surface.colour();
        box_triangles(self.centre, self.axes, self.half, colour, out);
    }
}

/// The twelve triangles of a box: centre, unit axes (right-handed) and half extents.
pub fn box_triangles(
    centre: Vec3,
    axes: [Vec3; 3],
    half: Vec3,
    colour: [f32; 3],
    out: &mut Vec<Triangle>,
) {
    let h = half.to_array();
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        for sign in [1.0f32, -1.0] {
            let face = centre + axes[k] * (sign * h[k]);
            let corner = |a: f32, b: f32| face + axes[i] * (a * h[i]) + axes[j] * (b * h[j]);
            let mut quad = [
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ];
            if sign < 0.0 {
                quad.reverse();
            }
            out.push(Triangle {
                corners: [quad[0], quad[1], quad[2]],
                colour,
            });
            out.push(Triangle {
                corners: [quad[0], quad[2], quad[3]],
                colour,
            });
        }
    }
}

/// The table top's box.
pub fn table_cuboid(spec: &TaskSpec) -> Cuboid {
    let t = &spec.table;
    Cuboid::new(
        Vec3::new(t.centre[0], t.centre[1], t.height - 0.5 * TABLE_THICKNESS),
        [Vec3::X, Vec3::Y, Vec3::Z],
        Vec3::new(0.5 * t.size[0], 0.5 * t.size[1], 0.5 * TABLE_THICKNESS),
        Surface::Table,
    )
}

/// Each fixture's boxes in the world.
pub fn fixture_cuboids(spec: &TaskSpec) -> Vec<Vec<Cuboid>> {
    spec.fixtures
        .iter()
        .map(|fixture| {
            fixture
                .boxes()
                .into_iter()
                .map(|(pose, half)| {
                    Cuboid::rotated(pose.translation, pose.rotation, half, Surface::Fixture)
                })
                .collect()
        })
        .collect()
}

/// Each fixture's pose in the world.
pub fn fixture_poses(spec: &TaskSpec) -> Vec<Affine3A> {
    spec.fixtures
        .iter()
        .map(|fixture| {
            let placed = fixture.pose();
            Affine3A::from_rotation_translation(placed.rotation, placed.translation)
        })
        .collect()
}

/// The parts of a scene that never move: the table top and the fixtures.
pub fn static_triangles(spec: &TaskSpec) -> Vec<Triangle> {
    let mut out = Vec::new();
    table_cuboid(spec).triangles(&mut out);
    for cuboid in fixture_cuboids(spec).iter().flatten() {
        cuboid.triangles(&mut out);
    }
    out
}

/// The robot's rigid parts: its seven links (each turning with its joint;
/// the last carries the hand and the palm) and the two fingers.
pub const ROBOT_PARTS: [&str; 9] = [
    "link1",
    "link2",
    "link3",
    "link4",
    "link5",
    "link6",
    "link7",
    "finger_left",
    "finger_right",
];

fn vec3(v: &nalgebra::Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn quat(q: &nalgebra::UnitQuaternion<f64>) -> Quat {
    let q = q.quaternion();
    Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32)
}

/// Where each of [`ROBOT_PARTS`] is in `scene` now: a link's frame turned
/// by its joint's angle, a finger's body pose.
pub fn robot_part_poses(scene: &Scene) -> Vec<Affine3A> {
    let frames = scene.robot.link_frames();
    let joints = scene.robot.joints();
    let mut poses: Vec<Affine3A> = joints
        .iter()
        .zip(&frames)
        .map(|(&angle, frame)| {
            let turned = frame.rotation
                * nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), angle);
            Affine3A::from_rotation_translation(quat(&turned), vec3(&frame.translation.vector))
        })
        .collect();
    for finger in scene.gripper.fingers() {
        let pose = scene.world.pose(finger);
        poses.push(Affine3A::from_rotation_translation(
            pose.rotation,
            pose.translation,
        ));
    }
    poses
}

/// The arm's links, its hand and the fingers where `scene` has them now,
/// each with the index of its part in [`ROBOT_PARTS`].
pub fn robot_cuboids(scene: &Scene) -> Vec<(usize, Cuboid)> {
    let frames = scene.robot.link_frames();
    let origin = |k: usize| vec3(&frames[k].translation.vector);
    let last = frames.len() - 1;
    let tool = frames[last];
    let down = vec3(&(tool.rotation * nalgebra::Vector3::z()));
    let flange = origin(last) - down * TOOL_OFFSET as f32;
    let hand = last - 1;
    let mut out = Vec::new();
    let mut segment = |part: usize, a: Vec3, b: Vec3, half_width: f32| {
        if let Some(cuboid) = Cuboid::segment(a, b, half_width, Surface::Arm) {
            out.push((part, cuboid));
        }
    };
    for k in 0..hand {
        segment(k, origin(k), origin(k + 1), LINK_HALF_WIDTH);
    }
    segment(hand, origin(hand), flange, LINK_HALF_WIDTH);
    // The hand down to the palm the fingers slide on, across the tool's y axis.
    let spec = scene.gripper.spec();
    let half = Vec3::from(spec.finger_half_extents);
    let palm_centre = origin(last) - down * (2.0 * half.z + PALM_HALF_THICKNESS);
    segment(hand, flange, palm_centre, 0.6 * LINK_HALF_WIDTH);
    let palm = Vec3::new(
        1.5 * half.x,
        0.5 * spec.max_gap + 2.0 * half.y,
        PALM_HALF_THICKNESS,
    );
    out.push((
        hand,
        Cuboid::rotated(palm_centre, quat(&tool.rotation), palm, Surface::Finger),
    ));
    for (k, finger) in scene.gripper.fingers().into_iter().enumerate() {
        let pose = scene.world.pose(finger);
        out.push((
            hand + 1 + k,
            Cuboid::rotated(pose.translation, pose.rotation, half, Surface::Finger),
        ));
    }
    out
}

/// The arm's links, its hand and the fingers where `scene` has them now, as triangles.
pub fn robot_triangles(scene: &Scene, out: &mut Vec<Triangle>) {
    for (_, cuboid) in robot_cuboids(scene) {
        cuboid.triangles(out);
    }
}

/// The object's look, fixed for a body: each particle's colour and the splat radius.
#[derive(Clone, Debug)]
pub struct ObjectLook {
    colours: Vec<[f32; 3]>,
    radius: f32,
}

impl ObjectLook {
    /// Colours from `look`'s checker on the rest shape; the radius from the rest spacing.
    pub fn new(body: &Body, look: &Look) -> Self {
        let colours = body
            .rest()
            .iter()
            .map(|p| {
                if look.checker <= 0.0 {
                    return look.colour;
                }
                let cell = (*p / look.checker).floor();
                let odd = (cell.x as i64 + cell.y as i64 + cell.z as i64).rem_euclid(2) == 1;
                let k = if odd { 0.7 } else { 1.0 };
                look.colour.map(|c| c * k)
            })
            .collect();
        Self {
            colours,
            radius: 0.75 * rest_spacing(body),
        }
    }

    /// Each particle's colour, in storage order.
    pub fn colours(&self) -> &[[f32; 3]] {
        &self.colours
    }

    /// The radius of each particle's splat (metres).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// The splats of the object at `positions` (storage order).
    pub fn splats(&self, positions: &[Vec3], out: &mut Vec<Splat>) {
        out.clear();
        out.extend(
            positions
                .iter()
                .zip(&self.colours)
                .map(|(&centre, &colour)| Splat {
                    centre,
                    radius: self.radius,
                    colour,
                }),
        );
    }
}

/// The median over particles of each one's shortest rest spring.
fn rest_spacing(body: &Body) -> f32 {
    let springs = body.springs();
    let mut shortest = vec![f32::INFINITY; body.len()];
    for ((&a, &b), &l) in springs.a.iter().zip(&springs.b).zip(&springs.rest_length) {
        shortest[a as usize] = shortest[a as usize].min(l);
        shortest[b as usize] = shortest[b as usize].min(l);
    }
    shortest.retain(|l| l.is_finite());
    if shortest.is_empty() {
        return 0.005;
    }
    let mid = shortest.len() / 2;
    *shortest.select_nth_unstable_by(mid, f32::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_box_face_points_outwards() {
        let mut out = Vec::new();
        let axes = [Vec3::X, Vec3::Y, Vec3::Z];
        box_triangles(
            Vec3::ONE,
            axes,
            Vec3::new(0.1, 0.2, 0.3),
            [1.0; 3],
            &mut out,
        );
        assert_eq!(out.len(), 12);
        for t in out {
            let [a, b, c] = t.corners;
            let normal = (b - a).cross(c - a);
            let centre = (a + b + c) / 3.0;
            assert!(normal.dot(centre - Vec3::ONE) > 0.0, "{t:?}");
        }
    }
}
