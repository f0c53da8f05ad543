//! The CPU renderer: the task's front camera and the wrist camera on the end
//! effector, drawing the table, fixtures, arm, fingers and the object, at
//! the cameras' size or a smaller one, with optional depth; flat-shaded, or
//! as 3D Gaussian splats moved by the physics ([`RendererKind`]).
//! Deterministic: the same scene gives the same bytes on any thread count.

pub mod geometry;
pub mod raster;
pub mod splat_assets;
pub mod splat_scene;
pub mod texture;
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
use splat::StageTimes;
use splat::motion::BindError;
use splat_scene::{SplatFollow, SplatScene, SplatSceneError};
use view::View;

/// The light's direction of travel: from above, a little from the front.
pub const LIGHT: Vec3 = Vec3::new(-0.3, 0.2, -1.0);
const BACKGROUND: [f32; 3] = [0.78, 0.82, 0.86];

/// How to render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Image size (width, height); the cameras' own when `None`.
    pub size: Option<(usize, usize)>,
    /// Keep each image's depth buffer.
    pub depth: bool,
    /// Flat shading or splats.
    pub kind: RendererKind,
}

/// How the scene is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RendererKind {
    /// Flat-shaded boxes, and a shaded ball per particle.
    #[default]
    Flat,
    /// The task's 3D Gaussian splats, the object's moved by its particles.
    Splat,
}

impl crate::names::Named for RendererKind {
    const ALL: &'static [Self] = &[Self::Splat, Self::Flat];

    fn name(self) -> &'static str {
        match self {
            Self::Flat => "flat",
            Self::Splat => "splat",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Self::Flat => "Flat-shaded boxes, and a shaded ball per particle",
            Self::Splat => {
                "The task's 3D Gaussian splats, the object's moved by its particles (the default where the task has splat assets)"
            }
        }
    }
}

impl RendererKind {
    /// `asked`, or else `task`'s default: splats where it has splat assets.
    pub fn for_task(asked: Option<Self>, task: &Task) -> Self {
        asked.unwrap_or(match task.splats {
            Some(_) => Self::Splat,
            None => Self::Flat,
        })
    }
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

    /// The renderer of `task` of `kind` at `size` (the cameras' own when
    /// `None`), if there are cameras; a size without cameras is refused.
    pub fn renderer(
        self,
        task: &Task,
        size: Option<(usize, usize)>,
        kind: RendererKind,
    ) -> Result<Option<Renderer>, String> {
        self.check(size)?;
        let options = RenderOptions {
            size,
            depth: false,
            kind,
        };
        match self {
            Self::Both => Renderer::new(task, options)
                .map(Some)
                .map_err(|e| e.to_string()),
            Self::None => Ok(None),
        }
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
    style: Style,
}

/// What a renderer draws with.
#[derive(Clone, Debug)]
enum Style {
    /// Flat shading: the static triangles and the object's look.
    Flat {
        statics: Vec<Triangle>,
        look: ObjectLook,
    },
    /// The task's splats.
    Splat(Box<SplatScene>),
}

/// What a renderer carries from one frame of an episode to the next: with
/// splats, the object's Gaussians as its particles have moved them.
#[derive(Clone, Debug)]
pub struct RenderState {
    follow: Option<SplatFollow>,
}

/// Why an episode's images cannot start.
#[derive(Debug, thiserror::Error)]
#[error("the object's Gaussians cannot be bound to its particles at the first frame: {0}")]
pub struct StartError(#[from] BindError);

fn affine(pose: &Isometry3<f64>) -> Affine3A {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Affine3A::from_rotation_translation(
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
    )
}

impl Renderer {
    /// A renderer for `task`'s cameras and look, of `options.kind`; splats
    /// are refused for a task without splat assets, or with one unreadable.
    pub fn new(task: &Task, options: RenderOptions) -> Result<Self, SplatSceneError> {
        let style = match options.kind {
            RendererKind::Flat => Style::Flat {
                statics: static_triangles(&task.spec),
                look: ObjectLook::new(&task.body, &task.spec.look),
            },
            RendererKind::Splat => Style::Splat(Box::new(SplatScene::load(task)?)),
        };
        Ok(Self {
            front: task.spec.cameras.front.clone(),
            wrist: task.spec.cameras.wrist.clone(),
            options,
            style,
        })
    }

    /// Which renderer this is.
    pub fn kind(&self) -> RendererKind {
        self.options.kind
    }

    /// How many Gaussians a frame draws (none when flat-shaded).
    pub fn gaussians(&self) -> usize {
        match &self.style {
            Style::Flat { .. } => 0,
            Style::Splat(splats) => splats.len(),
        }
    }

    /// The state of an episode whose first frame is `scene` as it is now.
    pub fn start(&self, scene: &Scene) -> Result<RenderState, StartError> {
        let follow = match &self.style {
            Style::Flat { .. } => None,
            Style::Splat(splats) => Some(splats.start(&scene.state.x)?),
        };
        Ok(RenderState { follow })
    }

    /// Carries `state` to `scene` as it is now, drawing nothing (for frames
    /// not filmed).
    pub fn follow(&self, state: &mut RenderState, scene: &Scene) {
        if let (Style::Splat(splats), Some(follow)) = (&self.style, state.follow.as_mut()) {
            splats.follow(follow, &scene.state.x);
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

    /// Both cameras' images of `scene` as it is now, `state` carried to it.
    pub fn render(&self, state: &mut RenderState, scene: &Scene) -> CameraImages {
        self.render_timed(state, scene).0
    }

    /// [`Self::render`], with the time each splatting stage took for the
    /// front and the wrist camera (none when flat-shaded).
    pub fn render_timed(
        &self,
        state: &mut RenderState,
        scene: &Scene,
    ) -> (CameraImages, Option<[StageTimes; 2]>) {
        self.follow(state, scene);
        let depth = self.options.depth;
        match (&self.style, &state.follow) {
            (Style::Splat(splats), Some(follow)) => {
                let robot = splats.robot(scene);
                let draw = |camera: &Camera| {
                    splats.draw(&self.view(camera, scene), &robot, follow, BACKGROUND, depth)
                };
                let ((front, front_times), (wrist, wrist_times)) =
                    rayon::join(|| draw(&self.front), || draw(&self.wrist));
                let images = CameraImages { front, wrist };
                (images, Some([front_times, wrist_times]))
            }
            (Style::Splat(_), None) => unreachable!("a splat renderer's states are started by it"),
            (Style::Flat { statics, look }, _) => {
                let frame_parts = FrameParts::new(statics, look, scene);
                let frame = frame_parts.frame();
                let draw = |camera: &Camera| rasterise(&self.view(camera, scene), &frame, depth);
                let (front, wrist) = rayon::join(|| draw(&self.front), || draw(&self.wrist));
                (CameraImages { front, wrist }, None)
            }
        }
    }

    /// Draws `scene` into `front` and `wrist` (each width x height x 3 RGB
    /// at [`Self::size`]), the same pixels [`Self::render`] gives.
    ///
    /// # Panics
    /// If a buffer's length is not that of one image.
    pub fn render_into(
        &self,
        state: &mut RenderState,
        scene: &Scene,
        front: &mut [u8],
        wrist: &mut [u8],
    ) {
        match &self.style {
            Style::Splat(_) => {
                let images = self.render(state, scene);
                front.copy_from_slice(&images.front.rgb);
                wrist.copy_from_slice(&images.wrist.rgb);
            }
            Style::Flat { statics, look } => {
                let frame_parts = FrameParts::new(statics, look, scene);
                let frame = frame_parts.frame();
                let (width, height) = self.size();
                let draw = |camera: &Camera, rgb: &mut [u8]| {
                    let mut depth = vec![f32::INFINITY; width * height];
                    rasterise_into(&self.view(camera, scene), &frame, rgb, &mut depth);
                };
                rayon::join(|| draw(&self.front, front), || draw(&self.wrist, wrist));
            }
        }
    }
}

/// What one frame draws.
struct FrameParts {
    triangles: Vec<Triangle>,
    splats: Vec<Splat>,
}

impl FrameParts {
    /// The primitives of `scene`: the static ones, the robot's and the object's.
    fn new(statics: &[Triangle], look: &ObjectLook, scene: &Scene) -> Self {
        let mut triangles = statics.to_vec();
        robot_triangles(scene, &mut triangles);
        let mut splats: Vec<Splat> = Vec::with_capacity(scene.state.len());
        look.splats(&scene.state.x, &mut splats);
        Self { triangles, splats }
    }

    fn frame(&self) -> Frame<'_> {
        Frame {
            triangles: &self.triangles,
            splats: &self.splats,
            light: LIGHT,
            background: BACKGROUND,
        }
    }
}
