//! A task's scene as 3D Gaussian splats: the files its task names, loaded
//! once (the background as it is, each fixture placed by its pose, the
//! robot's parts kept in their frames, the object bound to its particles at
//! rest), and, per episode, the object's Gaussians carried by the particles
//! from frame to frame as PhysTwin carries them ([`SplatFollow`]).

use glam::Vec3;
use std::path::PathBuf;
use thiserror::Error;

use super::geometry::{ROBOT_PARTS, fixture_poses, robot_part_poses};
use super::raster::Image;
use super::splat::motion::{BindError, Binding};
use super::splat::rigid::RigidParts;
use super::splat::{
    Backdrop, Camera, Gaussians, PlyError, RenderSettings, StageTimes, read_ply, render_timed,
};
use super::splat_assets::AssetPaths;
use super::view::View;
use crate::episode::scene::Scene;
use crate::task::spec::{SplatSpec, Task};

/// Why a task's splats could not be loaded.
#[derive(Debug, Error)]
pub enum SplatSceneError {
    /// The task file names no splat files.
    #[error(
        "task `{0}` has no splat assets (no [splats] in its task file): render it with --renderer flat, or name its files (docs/guide.md, \"Splat assets\")"
    )]
    NoSplats(String),
    /// A file could not be read, or is not a 3DGS PLY.
    #[error(transparent)]
    Read(#[from] PlyError),
    /// The object's Gaussians cannot be bound to its particles.
    #[error("{}: {source}", path.display())]
    Bind {
        /// The object's splat file.
        path: PathBuf,
        /// Why.
        source: BindError,
    },
}

/// A task's splats, loaded.
#[derive(Clone, Debug)]
pub struct SplatScene {
    /// The background, in the world.
    background: Gaussians,
    /// The fixtures, placed in the world.
    fixtures: Gaussians,
    /// The robot's parts, each in its frame.
    robot: RigidParts,
    /// The object's Gaussians at rest.
    object: Gaussians,
    /// The particles at rest (storage order).
    rest: Vec<Vec3>,
    /// The object's Gaussians bound to the particles at rest.
    at_rest: Binding,
}

/// One episode's object Gaussians, and the particles that last moved them.
#[derive(Clone, Debug)]
pub struct SplatFollow {
    binding: Binding,
    particles: Vec<Vec3>,
    object: Gaussians,
}

fn read(path: &std::path::Path) -> Result<Gaussians, PlyError> {
    read_ply(path).map(|(gaussians, _)| gaussians)
}

impl SplatScene {
    /// Loads the splat files `task` names.
    pub fn load(task: &Task) -> Result<Self, SplatSceneError> {
        let files: &SplatSpec = task
            .splats
            .as_ref()
            .ok_or_else(|| SplatSceneError::NoSplats(task.spec.name.clone()))?;
        let background = read(&files.background)?;
        // The task check holds every fixture to a file.
        let fixture_sets = task
            .spec
            .fixtures
            .iter()
            .filter_map(|f| files.fixtures.get(&f.name))
            .map(|path| read(path))
            .collect::<Result<Vec<_>, _>>()?;
        let fixtures = RigidParts::new(&fixture_sets)
            .posed(&fixture_poses(&task.spec))
            .expect("one pose per fixture");
        let parts = ROBOT_PARTS
            .iter()
            .map(|part| read(&AssetPaths::robot_part(&files.robot, part)))
            .collect::<Result<Vec<_>, _>>()?;
        let object = read(&files.object)?;
        let rest = task.body.rest().to_vec();
        let at_rest =
            Binding::new(&rest, &object.positions).map_err(|source| SplatSceneError::Bind {
                path: files.object.clone(),
                source,
            })?;
        Ok(Self {
            background,
            fixtures,
            robot: RigidParts::new(&parts),
            object,
            rest,
            at_rest,
        })
    }

    /// How many Gaussians a frame draws.
    pub fn len(&self) -> usize {
        self.background.len() + self.fixtures.len() + self.robot.local.len() + self.object.len()
    }

    /// Whether a frame draws none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// An episode whose first frame has the particles at `particles`
    /// (storage order): the object's Gaussians are carried there from rest
    /// in one step, then bound to the particles as they are now.
    pub fn start(&self, particles: &[Vec3]) -> Result<SplatFollow, BindError> {
        let mut object = self.object.clone();
        self.at_rest.advance(&self.rest, particles, &mut object);
        let binding = Binding::new(particles, &object.positions)?;
        Ok(SplatFollow {
            binding,
            particles: particles.to_vec(),
            object,
        })
    }

    /// Carries `follow`'s object Gaussians to the particles at `particles`.
    pub fn follow(&self, follow: &mut SplatFollow, particles: &[Vec3]) {
        if follow.particles.as_slice() == particles {
            return;
        }
        follow
            .binding
            .advance(&follow.particles, particles, &mut follow.object);
        follow.particles.clear();
        follow.particles.extend_from_slice(particles);
    }

    /// The robot's Gaussians where `scene` has its parts.
    pub fn robot(&self, scene: &Scene) -> Gaussians {
        self.robot
            .posed(&robot_part_poses(scene))
            .expect("one pose per robot part")
    }

    /// `view`'s image of the scene with the robot's Gaussians `robot` and
    /// the object's of `follow`, over `background`; with its depth when
    /// `depth`; and the time each stage took.
    pub fn draw(
        &self,
        view: &View,
        robot: &Gaussians,
        follow: &SplatFollow,
        background: [f32; 3],
        depth: bool,
    ) -> (Image, StageTimes) {
        let camera = Camera {
            fx: view.fx,
            fy: view.fy,
            cx: view.cx,
            cy: view.cy,
            world_to_camera: view.world_to_camera,
            width: view.width,
            height: view.height,
        };
        let sets = [&self.background, &self.fixtures, robot, &follow.object];
        let (image, times) = render_timed(
            &sets,
            &camera,
            Backdrop::Colour(background),
            // The wrist camera sees the fingers and the object a few
            // centimetres away, nearer than the reference's 0.2 m: cull where
            // the flat rasteriser clips.
            RenderSettings {
                near: super::raster::NEAR,
                ..RenderSettings::default()
            },
        )
        .expect("a colour backdrop fits any image");
        let image = Image {
            width: image.width,
            height: image.height,
            rgb: image.rgb8(),
            depth: depth.then_some(image.depth),
        };
        (image, times)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::geometry::robot_cuboids;
    use glam::{Affine3A, Quat};
    use std::path::Path;

    fn rope() -> Task {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/rope.toml");
        Task::from_file(&path).unwrap()
    }

    /// Whether `p` lies on the skin of the square-sectioned `link` (a box
    /// along its third axis), whichever way the box is turned about its axis.
    fn on_link(p: Vec3, link: &crate::render::geometry::Cuboid) -> bool {
        let local = p - link.centre;
        let along = local.dot(link.axes[2]);
        let radial = (local - link.axes[2] * along).length();
        let (width, length) = (link.half.x, link.half.z);
        let within = radial <= width * std::f32::consts::SQRT_2 + 1e-4;
        let side = along.abs() <= length + 1e-4 && radial >= width - 1e-4;
        let end = (along.abs() - length).abs() <= 1e-4;
        within && (side || end)
    }

    #[test]
    fn the_robots_gaussians_ride_on_its_links_wherever_the_arm_goes() {
        let task = rope();
        let splats = SplatScene::load(&task).unwrap();
        let mut scene = Scene::new(&task, task.body.rest_state()).unwrap();
        let start = *scene.robot.joints();
        let mut command = scene.robot.state();
        // Position only: the rest of the command is the tool's quaternion and the gripper.
        command[0] -= 0.12;
        command[1] += 0.15;
        command[2] += 0.12;
        for _ in 0..40 {
            scene.robot.step(&command).unwrap();
        }
        let turned = start
            .iter()
            .zip(scene.robot.joints())
            .filter(|(a, b)| (*a - *b).abs() > 0.05)
            .count();
        assert!(turned >= 3, "the arm hardly moved: {start:?}");
        let posed = splats.robot(&scene);
        let cuboids = robot_cuboids(&scene);
        // Links 1 to 6, each one box from its joint to the next, where the
        // arm's kinematics puts them now (the seventh also holds the palm,
        // and the physics moves the fingers).
        let mut checked = 0;
        for (i, &part) in splats.robot.part.iter().enumerate() {
            if part as usize >= ROBOT_PARTS.len() - 3 {
                continue;
            }
            let on = cuboids
                .iter()
                .filter(|(p, _)| *p == part as usize)
                .any(|(_, c)| on_link(posed.positions[i], c));
            assert!(on, "Gaussian {i} of part {part} is off its link");
            checked += 1;
        }
        assert!(checked > 1000, "{checked}");
    }

    #[test]
    fn the_object_is_carried_from_rest_to_a_moved_first_frame() {
        let task = rope();
        let splats = SplatScene::load(&task).unwrap();
        let rest = task.body.rest();
        let centre = rest.iter().copied().sum::<Vec3>() / rest.len() as f32;
        let motion = Affine3A::from_translation(Vec3::new(0.04, -0.03, 0.01) + centre)
            * Affine3A::from_quat(Quat::from_rotation_z(0.35))
            * Affine3A::from_translation(-centre);
        let moved: Vec<Vec3> = rest.iter().map(|&p| motion.transform_point3(p)).collect();
        let mut follow = splats.start(&moved).unwrap();
        for (g, want) in follow.object.positions.iter().zip(&splats.object.positions) {
            let want = motion.transform_point3(*want);
            assert!((*g - want).length() < 1e-4, "{g} against {want}");
        }
        // Then frame by frame: back to rest.
        splats.follow(&mut follow, rest);
        for (g, want) in follow.object.positions.iter().zip(&splats.object.positions) {
            assert!((*g - *want).length() < 1e-4, "{g} against {want}");
        }
    }

    #[test]
    fn a_task_without_splats_is_refused_with_what_to_do() {
        let mut task = rope();
        task.splats = None;
        let message = SplatScene::load(&task).unwrap_err().to_string();
        assert!(
            message.contains("task `rope` has no splat assets")
                && message.contains("--renderer flat"),
            "{message}"
        );
        let mut task = rope();
        let missing = std::env::temp_dir().join("deformgen-no-such-background.ply");
        task.splats.as_mut().unwrap().background = missing.clone();
        let message = SplatScene::load(&task).unwrap_err().to_string();
        assert!(message.contains(missing.to_str().unwrap()), "{message}");
    }
}
