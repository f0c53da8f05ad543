//! The bundled splat assets, made from the scene's own geometry: every box
//! the flat renderer draws (the table, the fixtures, the arm's links, the
//! palm and the fingers) covered with flat Gaussians on a grid of its faces,
//! coloured by [`super::texture`]; a floor and four walls around the table;
//! and the object's Gaussians, one per particle at rest, coloured as the
//! flat renderer colours it. Not photoreal, but the same files, the same
//! loader and the same motion as a scan's. `deformgen make-splats` writes
//! them; `assets/splats/make.sh` is the command that made the bundled ones.

use glam::{Affine3A, Mat3, Quat, Vec3};
use std::path::{Path, PathBuf};

use super::LIGHT;
use super::geometry::{
    Cuboid, ObjectLook, ROBOT_PARTS, Surface, fixture_cuboids, fixture_poses, robot_cuboids,
    robot_part_poses, table_cuboid,
};
use super::raster::shade;
use super::splat::gaussians::dc_of_colour;
use super::splat::sh::C1;
use super::splat::{Gaussians, PlyError, write_ply};
use super::texture::{Material, colour};
use crate::episode::scene::{Scene, SceneError};
use crate::task::spec::Task;

/// Grid spacing of each material's Gaussians (metres).
fn spacing(material: Material) -> f32 {
    match material {
        Material::Solid(Surface::Table) => 0.015,
        Material::Solid(Surface::Fixture) => 0.005,
        Material::Solid(Surface::Arm) => 0.008,
        Material::Solid(Surface::Finger) => 0.004,
        Material::Floor => 0.06,
        Material::Wall => 0.08,
    }
}

/// A face's Gaussians' standard deviation across it, per grid step.
const SPREAD: f32 = 1.1;
/// Their standard deviation through it, per grid step.
const THICKNESS: f32 = 0.1;
/// The opacity of a surface's Gaussians.
const SURFACE_OPACITY: f32 = 0.999;
/// The opacity of the object's Gaussians.
const OBJECT_OPACITY: f32 = 0.9;
/// How much brighter the arm looks face on than edge on (the degree-1 SH term).
const ARM_SHEEN: f32 = 0.08;
/// The floor lies this far under the table top (metres).
const FLOOR_DEPTH: f32 = 0.75;
/// The room's half extent around the table's centre (metres).
const ROOM_HALF: f32 = 1.8;
/// The walls' height above the floor (metres).
const WALL_HEIGHT: f32 = 2.6;

/// The Gaussians of one task's scene, each set in the frame it is moved in.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSplats {
    /// The table, the floor and the walls, in the world; never moved.
    pub background: Gaussians,
    /// Each fixture's Gaussians in its own frame, by fixture name.
    pub fixtures: Vec<(String, Gaussians)>,
    /// Each robot part's Gaussians in its frame, in [`ROBOT_PARTS`] order.
    pub robot: Vec<Gaussians>,
    /// The object's Gaussians in the world, at its rest shape.
    pub object: Gaussians,
}

/// A rectangle to cover: centre, unit edge directions `u` and `v` (its
/// normal is u x v) and half extents along them.
struct Rectangle {
    centre: Vec3,
    u: Vec3,
    v: Vec3,
    half: (f32, f32),
}

/// How a surface is lit and shines, in the frame it is covered in.
#[derive(Clone, Copy)]
struct Lighting {
    /// Towards the sun, unit.
    sun: Vec3,
    /// With SH degree 1: how much brighter it looks face on than edge on.
    sheen: f32,
}

impl Lighting {
    /// The scene's sun seen from a frame placed at `to_world`, and `sheen`.
    fn in_frame(to_world: &Affine3A, sheen: f32) -> Self {
        let towards = -LIGHT.normalize();
        Self {
            sun: to_world.inverse().transform_vector3(towards).normalize(),
            sheen,
        }
    }
}

/// Covers `rect` with Gaussians of `material` on a grid, lit by `light`'s
/// sun as the flat renderer lights a face (baked).
fn cover(out: &mut Gaussians, rect: &Rectangle, material: Material, light: Lighting) {
    let step = spacing(material);
    let count = |half: f32| ((2.0 * half / step).ceil() as usize).max(1);
    let (nu, nv) = (count(rect.half.0), count(rect.half.1));
    let (du, dv) = (2.0 * rect.half.0 / nu as f32, 2.0 * rect.half.1 / nv as f32);
    let normal = rect.u.cross(rect.v);
    let rotation = Quat::from_mat3(&Mat3::from_cols(rect.u, rect.v, normal)).normalize();
    let scale = Vec3::new(SPREAD * du, SPREAD * dv, THICKNESS * du.min(dv));
    let mut sh = vec![0.0; out.sh_stride()];
    for a in 0..nu {
        for b in 0..nv {
            let p = rect.centre
                + rect.u * (-rect.half.0 + (a as f32 + 0.5) * du)
                + rect.v * (-rect.half.1 + (b as f32 + 0.5) * dv);
            let rgb = shade(colour(material, p), normal.dot(light.sun));
            sh[..3].copy_from_slice(&dc_of_colour(rgb));
            if out.degree >= 1 {
                // Seen along d, the degree-1 terms add sheen * (-d . normal).
                let k = light.sheen / C1;
                let terms = [k * normal.y, -k * normal.z, k * normal.x];
                for (j, term) in terms.into_iter().enumerate() {
                    sh[3 * (j + 1)..3 * (j + 2)].fill(term);
                }
            }
            out.push(p, scale, rotation, SURFACE_OPACITY, &sh);
        }
    }
}

/// Covers the faces of `cuboid` (all six, or all but the one facing down
/// when `open_below`).
fn cover_cuboid(out: &mut Gaussians, cuboid: &Cuboid, open_below: bool, light: Lighting) {
    let h = cuboid.half.to_array();
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        for sign in [1.0f32, -1.0] {
            let normal = cuboid.axes[k] * sign;
            if open_below && normal.z < -0.99 {
                continue;
            }
            let (u, v, half) = if sign > 0.0 {
                (cuboid.axes[i], cuboid.axes[j], (h[i], h[j]))
            } else {
                (cuboid.axes[j], cuboid.axes[i], (h[j], h[i]))
            };
            let rect = Rectangle {
                centre: cuboid.centre + normal * h[k],
                u,
                v,
                half,
            };
            let material = Material::Solid(cuboid.surface);
            cover(out, &rect, material, light);
        }
    }
}

/// The table (open below), the floor and four walls facing in.
fn background(task: &Task) -> Gaussians {
    let mut out = Gaussians::new(0);
    let light = Lighting::in_frame(&Affine3A::IDENTITY, 0.0);
    cover_cuboid(&mut out, &table_cuboid(&task.spec), true, light);
    let t = &task.spec.table;
    let floor = t.height - FLOOR_DEPTH;
    let middle = Vec3::new(t.centre[0], t.centre[1], floor);
    let half = (ROOM_HALF, ROOM_HALF);
    let rect = Rectangle {
        centre: middle,
        u: Vec3::X,
        v: Vec3::Y,
        half,
    };
    cover(&mut out, &rect, Material::Floor, light);
    let up = Vec3::Z * (0.5 * WALL_HEIGHT);
    let walls = [
        (-Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::X, Vec3::Z, Vec3::Y),
        (-Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::Y, Vec3::X, Vec3::Z),
    ];
    for (side, u, v) in walls {
        let along = |axis: Vec3| {
            if axis == Vec3::Z {
                0.5 * WALL_HEIGHT
            } else {
                ROOM_HALF
            }
        };
        let rect = Rectangle {
            centre: middle + side * ROOM_HALF + up,
            u,
            v,
            half: (along(u), along(v)),
        };
        cover(&mut out, &rect, Material::Wall, light);
    }
    out
}

/// The Gaussians of `task`'s scene: the background, the fixtures, the
/// robot (at its start pose, kept in its parts' frames) and the object.
pub fn scene_splats(task: &Task) -> Result<SceneSplats, SceneError> {
    let fixtures = task
        .spec
        .fixtures
        .iter()
        .zip(fixture_cuboids(&task.spec))
        .zip(fixture_poses(&task.spec))
        .map(|((fixture, boxes), pose)| {
            let (to_local, light) = (pose.inverse(), Lighting::in_frame(&pose, 0.0));
            let mut out = Gaussians::new(0);
            for cuboid in boxes {
                cover_cuboid(&mut out, &cuboid.transformed(&to_local), false, light);
            }
            (fixture.name.clone(), out)
        })
        .collect();
    let scene = Scene::new(task, task.body.rest_state())?;
    let poses = robot_part_poses(&scene);
    let mut robot: Vec<Gaussians> = ROBOT_PARTS.iter().map(|_| Gaussians::new(1)).collect();
    for (part, cuboid) in robot_cuboids(&scene) {
        let light = Lighting::in_frame(&poses[part], ARM_SHEEN);
        let local = cuboid.transformed(&poses[part].inverse());
        cover_cuboid(&mut robot[part], &local, false, light);
    }
    Ok(SceneSplats {
        background: background(task),
        fixtures,
        robot,
        object: object_splats(task),
    })
}

/// The object's Gaussians: one per particle at rest (storage order), round,
/// a little under the flat renderer's splat radius, of its colour lit as a
/// face looking up is.
fn object_splats(task: &Task) -> Gaussians {
    let look = ObjectLook::new(&task.body, &task.spec.look);
    let mut out = Gaussians::new(0);
    let scale = Vec3::splat(0.8 * look.radius());
    let lit = Vec3::Z.dot(-LIGHT.normalize());
    for (&p, &rgb) in task.body.rest().iter().zip(look.colours()) {
        let rgb = dc_of_colour(shade(rgb, lit));
        out.push(p, scale, Quat::IDENTITY, OBJECT_OPACITY, &rgb);
    }
    out
}

/// Where [`write_scene_splats`] puts the files of task `name` under `dir`:
/// all under `<name>/`, the robot's parts in `<name>/robot/` (its palm and
/// fingers are the task's gripper's).
pub struct AssetPaths {
    /// `<name>/robot/`.
    pub robot: PathBuf,
    /// `<name>/background.ply`.
    pub background: PathBuf,
    /// `<name>/object.ply`.
    pub object: PathBuf,
    /// `<name>/<fixture>.ply`, by fixture name.
    pub fixtures: Vec<(String, PathBuf)>,
}

impl AssetPaths {
    /// The paths of task `name`'s assets under `dir`, with `fixtures` named.
    pub fn new(dir: &Path, name: &str, fixtures: &[String]) -> Self {
        let own = dir.join(name);
        Self {
            robot: own.join("robot"),
            background: own.join("background.ply"),
            object: own.join("object.ply"),
            fixtures: fixtures
                .iter()
                .map(|f| (f.clone(), own.join(format!("{f}.ply"))))
                .collect(),
        }
    }

    /// The file of robot part `part` (one of [`ROBOT_PARTS`]) in folder `robot`.
    pub fn robot_part(robot: &Path, part: &str) -> PathBuf {
        robot.join(format!("{part}.ply"))
    }
}

/// Why assets could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MakeSplatsError {
    /// The task's scene could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A folder could not be made.
    #[error("cannot create {}: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] PlyError),
}

/// Writes `splats` of task `name` under `dir` (see [`AssetPaths`]) and
/// gives the paths with how many Gaussians each file holds.
pub fn write_scene_splats(
    splats: &SceneSplats,
    dir: &Path,
    name: &str,
) -> Result<Vec<(PathBuf, usize)>, MakeSplatsError> {
    let names: Vec<String> = splats.fixtures.iter().map(|(n, _)| n.clone()).collect();
    let paths = AssetPaths::new(dir, name, &names);
    // The robot's folder is inside the task's.
    std::fs::create_dir_all(&paths.robot).map_err(|source| MakeSplatsError::Folder {
        path: paths.robot.clone(),
        source,
    })?;
    let mut files: Vec<(PathBuf, &Gaussians)> = vec![
        (paths.background.clone(), &splats.background),
        (paths.object.clone(), &splats.object),
    ];
    for ((_, path), (_, gaussians)) in paths.fixtures.iter().zip(&splats.fixtures) {
        files.push((path.clone(), gaussians));
    }
    for (part, gaussians) in ROBOT_PARTS.iter().zip(&splats.robot) {
        files.push((AssetPaths::robot_part(&paths.robot, part), gaussians));
    }
    let mut written = Vec::with_capacity(files.len());
    for (path, gaussians) in files {
        write_ply(&path, gaussians)?;
        written.push((path, gaussians.len()));
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether `a` and `b` hold the same Gaussians, to float rounding (the
    /// system's maths library may round its last bit otherwise elsewhere).
    fn same_gaussians(a: &Gaussians, b: &Gaussians) -> bool {
        let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * (1.0 + x.abs().max(y.abs()));
        let vectors = |x: &[Vec3], y: &[Vec3]| {
            x.iter()
                .zip(y)
                .all(|(p, q)| (0..3).all(|k| close(p[k], q[k])))
        };
        a.len() == b.len()
            && a.degree == b.degree
            && vectors(&a.positions, &b.positions)
            && vectors(&a.scales, &b.scales)
            && a.rotations
                .iter()
                .zip(&b.rotations)
                .all(|(p, q)| p.dot(*q).abs() > 1.0 - 1e-5)
            && a.opacities
                .iter()
                .zip(&b.opacities)
                .all(|(p, q)| close(*p, *q))
            && a.sh.iter().zip(&b.sh).all(|(p, q)| close(*p, *q))
    }

    /// `assets/splats/make.sh` made the bundled files: making them again
    /// gives the same Gaussians, so an edit of the scene or of this file
    /// shows until they are made anew.
    #[test]
    fn the_bundled_splat_assets_are_what_make_splats_writes() {
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
        let out = tempfile::tempdir().unwrap();
        for name in ["rope", "toy", "cloth"] {
            let task = Task::from_file(&assets.join("tasks").join(format!("{name}.toml"))).unwrap();
            let splats = scene_splats(&task).unwrap();
            assert!(splats.robot.iter().any(|part| part.degree == 1));
            for (path, count) in write_scene_splats(&splats, out.path(), name).unwrap() {
                let relative = path.strip_prefix(out.path()).unwrap();
                let bundled = assets.join("splats").join(relative);
                let read = |p: &Path| super::super::splat::read_ply(p).map(|(g, _)| g);
                let same = match (read(&bundled), read(&path)) {
                    (Ok(a), Ok(b)) => same_gaussians(&a, &b),
                    _ => false,
                };
                assert!(
                    same,
                    "{} differs from what make-splats writes ({count} Gaussians): run assets/splats/make.sh",
                    bundled.display()
                );
            }
        }
    }
}
