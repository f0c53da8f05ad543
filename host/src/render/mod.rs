//! The CPU renderer: the task's front camera and the wrist camera on the end
//! effector, drawing the table, fixtures, arm, fingers and the object, at
//! the cameras' size or a smaller one, with optional depth. Deterministic:
//! the same scene gives the same bytes on any thread count.

pub mod geometry;
pub mod raster;
pub mod view;

/// The 3D Gaussian splatting renderer (the `deformgen-splat` crate).
pub use deformgen_splat as splat;

use glam::{Affine3A, Quat, Vec3};
use nalgebra::Isometry3;

use crate::episode::scene::Scene;
use crate::robot::controller::flange_of;
use crate::task::spec::{Camera, Mount, Task};
use geometry::{ObjectLook, robot_triangles, static_triangles};
use raster::{Frame, Image, Splat, Triangle, rasterise, rasterise_into};
use view::View;

/// The light's direction of travel: from above, a little from the front.
const LIGHT: Vec3 = Vec3::new(-0.3, 0.2, -1.0);
const BACKGROUND: [f32; 3] = [0.78, 0.82, 0.86];

/// How to render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Image size (width, height); the cameras' own when `None`.
    pub size: Option<(usize, usize)>,
    /// Keep each image's depth buffer.
    pub depth: bool,
}

/// Which cameras a run renders: both (front and wrist), or none, for
/// policies that read only the state and the keypoints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cameras {
    /// The front and the wrist camera.
    #[default]
    Both,
    /// No images: nothing is rendered or encoded.
    None,
}

impl crate::names::Named for Cameras {
    const ALL: &'static [Self] = &[Self::Both, Self::None];

    fn name(self) -> &'static str {
        match self {
            Self::Both => "both",
            Self::None => "none",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Self::Both => "The front and the wrist camera",
            Self::None => "No images: nothing is rendered or encoded",
        }
    }
}

impl Cameras {
    /// Refuses an image size without cameras.
    pub fn check(self, size: Option<(usize, usize)>) -> Result<(), String> {
        match (self, size) {
            (Self::None, Some((w, h))) => Err(format!(
                "--size {w}x{h} sets the image size, but --cameras none renders no images: drop one of them"
            )),
            _ => Ok(()),
        }
    }

    /// The renderer of `task` at `size` (the cameras' own when `None`), if
    /// there are cameras; a size without cameras is refused.
    pub fn renderer(
        self,
        task: &Task,
        size: Option<(usize, usize)>,
    ) -> Result<Option<Renderer>, String> {
        self.check(size)?;
        let options = RenderOptions { size, depth: false };
        Ok((self == Self::Both).then(|| Renderer::new(task, options)))
    }
}

/// Both cameras' images of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraImages {
    /// The fixed front camera.
    pub front: Image,
    /// The wrist camera.
    pub wrist: Image,
}

/// Renders the scenes of one task.
#[derive(Clone, Debug)]
pub struct Renderer {
    front: Camera,
    wrist: Camera,
    options: RenderOptions,
    statics: Vec<Triangle>,
    look: ObjectLook,
}

fn affine(pose: &Isometry3<f64>) -> Affine3A {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Affine3A::from_rotation_translation(
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
    )
}

impl Renderer {
    /// A renderer for `task`'s cameras and look.
    pub fn new(task: &Task, options: RenderOptions) -> Self {
        Self {
            front: task.spec.cameras.front.clone(),
            wrist: task.spec.cameras.wrist.clone(),
            options,
            statics: static_triangles(&task.spec),
            look: ObjectLook::new(&task.body, &task.spec.look),
        }
    }

    /// The image size (width, height) of both cameras.
    pub fn size(&self) -> (usize, usize) {
        self.options
            .size
            .unwrap_or((self.front.width as usize, self.front.height as usize))
    }

    /// The view of `camera` in `scene`: base-mounted cameras stand still,
    /// tool-mounted ones ride on the flange.
    fn view(&self, camera: &Camera, scene: &Scene) -> View {
        let mount = match camera.mount {
            Mount::Base => Affine3A::IDENTITY,
            Mount::Tool => affine(&flange_of(&scene.robot.tool_pose())),
        };
        View::new(camera, mount, Some(self.size()))
    }

    /// Both cameras' images of `scene` as it is now.
    pub fn render(&self, scene: &Scene) -> CameraImages {
        let frame_parts = self.frame_parts(scene);
        let frame = frame_parts.frame();
        let draw =
            |camera: &Camera| rasterise(&self.view(camera, scene), &frame, self.options.depth);
        let (front, wrist) = rayon::join(|| draw(&self.front), || draw(&self.wrist));
        CameraImages { front, wrist }
    }

    /// Draws `scene` into `front` and `wrist` (each width x height x 3 RGB
    /// at [`Self::size`]), the same pixels [`Self::render`] gives.
    ///
    /// # Panics
    /// If a buffer's length is not that of one image.
    pub fn render_into(&self, scene: &Scene, front: &mut [u8], wrist: &mut [u8]) {
        let frame_parts = self.frame_parts(scene);
        let frame = frame_parts.frame();
        let (width, height) = self.size();
        let draw = |camera: &Camera, rgb: &mut [u8]| {
            let mut depth = vec![f32::INFINITY; width * height];
            rasterise_into(&self.view(camera, scene), &frame, rgb, &mut depth);
        };
        rayon::join(|| draw(&self.front, front), || draw(&self.wrist, wrist));
    }

    /// The primitives of `scene`: the static ones, the robot's and the object's.
    fn frame_parts(&self, scene: &Scene) -> FrameParts {
        let mut triangles = self.statics.clone();
        robot_triangles(scene, &mut triangles);
        let mut splats: Vec<Splat> = Vec::with_capacity(scene.state.len());
        self.look.splats(&scene.state.x, &mut splats);
        FrameParts { triangles, splats }
    }
}

/// What one frame draws.
struct FrameParts {
    triangles: Vec<Triangle>,
    splats: Vec<Splat>,
}

impl FrameParts {
    fn frame(&self) -> Frame<'_> {
        Frame {
            triangles: &self.triangles,
            splats: &self.splats,
            light: LIGHT,
            background: BACKGROUND,
        }
    }
}
