//! What a scene looks like: the table, the fixtures, the arm and the fingers
//! as shaded boxes, and the object as one splat per particle, coloured by a
//! checker laid on its rest shape so its deformation shows.

use glam::{Quat, Vec3};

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

fn rotated_box(
    translation: Vec3,
    rotation: Quat,
    half: Vec3,
    colour: [f32; 3],
    out: &mut Vec<Triangle>,
) {
    let axes = [rotation * Vec3::X, rotation * Vec3::Y, rotation * Vec3::Z];
    box_triangles(translation, axes, half, colour, out);
}

/// A box of square section from `a` to `b`.
fn segment_box(a: Vec3, b: Vec3, half_width: f32, colour: [f32; 3], out: &mut Vec<Triangle>) {
    let along = b - a;
    let length = along.length();
    if length < 1e-4 {
        return;
    }
    let axis = along / length;
    let (e0, e1) = axis.any_orthonormal_pair();
    box_triangles(
        0.5 * (a + b),
        [e0, e1, axis],
        Vec3::new(half_width, half_width, 0.5 * length),
        colour,
        out,
    );
}

/// The parts of a scene that never move: the table top and the fixtures.
pub fn static_triangles(spec: &TaskSpec) -> Vec<Triangle> {
    let mut out = Vec::new();
    let t = &spec.table;
    box_triangles(
        Vec3::new(t.centre[0], t.centre[1], t.height - 0.5 * TABLE_THICKNESS),
        [Vec3::X, Vec3::Y, Vec3::Z],
        Vec3::new(0.5 * t.size[0], 0.5 * t.size[1], 0.5 * TABLE_THICKNESS),
        TABLE_COLOUR,
        &mut out,
    );
    for fixture in &spec.fixtures {
        for (pose, half) in fixture.boxes() {
            rotated_box(
                pose.translation,
                pose.rotation,
                half,
                FIXTURE_COLOUR,
                &mut out,
            );
        }
    }
    out
}

/// The arm's links, its hand and the fingers where `scene` has them now.
pub fn robot_triangles(scene: &Scene, out: &mut Vec<Triangle>) {
    let frames = scene.robot.link_frames();
    let origin = |k: usize| {
        let t = frames[k].translation.vector;
        Vec3::new(t.x as f32, t.y as f32, t.z as f32)
    };
    let last = frames.len() - 1;
    let tool = frames[last];
    let down = tool.rotation * nalgebra::Vector3::z();
    let down = Vec3::new(down.x as f32, down.y as f32, down.z as f32);
    let flange = origin(last) - down * TOOL_OFFSET as f32;
    for k in 0..last - 1 {
        segment_box(origin(k), origin(k + 1), LINK_HALF_WIDTH, ARM_COLOUR, out);
    }
    segment_box(origin(last - 1), flange, LINK_HALF_WIDTH, ARM_COLOUR, out);
    // The hand down to the palm the fingers slide on, across the tool's y axis.
    let spec = scene.gripper.spec();
    let half = Vec3::from(spec.finger_half_extents);
    let palm_centre = origin(last) - down * (2.0 * half.z + PALM_HALF_THICKNESS);
    segment_box(flange, palm_centre, 0.6 * LINK_HALF_WIDTH, ARM_COLOUR, out);
    let q = tool.rotation.quaternion();
    let rotation = Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32);
    let palm = Vec3::new(
        1.5 * half.x,
        0.5 * spec.max_gap + 2.0 * half.y,
        PALM_HALF_THICKNESS,
    );
    rotated_box(palm_centre, rotation, palm, FINGER_COLOUR, out);
    for finger in scene.gripper.fingers() {
        let pose = scene.world.pose(finger);
        rotated_box(pose.translation, pose.rotation, half, FINGER_COLOUR, out);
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
