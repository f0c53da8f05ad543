//! Task files (`assets/tasks/*.toml`): the object, the table and fixtures,
//! the cameras, the integrator, the augmentation and warping parameters of
//! pipeline.md, and the success criterion with its thresholds. Unknown keys
//! are errors; every problem names the file and the field.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::cloth_folding::ClothFolding;
use super::keypoints::{DEFAULT_KEYPOINTS, Keypoints};
use super::rope_routing::RopeRouting;
use super::toy_packing::{OrientedBox, ToyPacking, ToyRule};
use crate::robot::gripper::GripperSpec;
use crate::sim::body::Body;
use crate::sim::fixture::FixtureSpec;
use crate::sim::integrator::IntegratorKind;
use crate::sim::material::ContactRule;
use crate::sim::object::{ObjectError, ObjectSpec};
use crate::sim::rigid_world::TableSpec;

/// How the warp's rotation is restricted and how it fades over the
/// manipulation: the warp plugins' own types, read from the task file.
pub use deformgen_warp_math::{Decay, RotationMode};

/// Why a task could not be loaded.
#[derive(Debug, Error)]
pub enum TaskError {
    /// The file could not be read.
    #[error("cannot read task file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a valid task description (missing field, unknown key, wrong type).
    #[error("task file {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the TOML reader said, with the field and line.
        source: toml::de::Error,
    },
    /// The object could not be loaded.
    #[error("task file {path}: field `object`: {source}")]
    Object {
        /// The task file.
        path: PathBuf,
        /// Why.
        source: Box<ObjectError>,
    },
    /// A value is out of range.
    #[error("task file {path}: field `{field}`: {problem}")]
    Invalid {
        /// The task file.
        path: PathBuf,
        /// The field.
        field: String,
        /// What is wrong.
        problem: String,
    },
}

/// Where a camera is mounted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mount {
    /// Fixed in the robot base frame.
    Base,
    /// On the end effector.
    Tool,
}

/// A pinhole camera, OpenCV convention (z forward, y down).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Focal lengths and principal point (pixels).
    pub fx: f32,
    /// See `fx`.
    pub fy: f32,
    /// See `fx`.
    pub cx: f32,
    /// See `fx`.
    pub cy: f32,
    /// Camera-to-mount rotation, by rows.
    pub rotation: [[f32; 3]; 3],
    /// Camera position in the mount frame (metres).
    pub position: [f32; 3],
    /// What the camera is fixed to.
    pub mount: Mount,
}

/// How the object looks in the rendered images.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Look {
    /// Base colour of the object (linear RGB in [0, 1]).
    pub colour: [f32; 3],
    /// Edge of the checker texture laid on the rest shape (metres; 0: plain colour).
    pub checker: f32,
}

impl Default for Look {
    fn default() -> Self {
        Self {
            colour: [0.85, 0.45, 0.15],
            checker: 0.03,
        }
    }
}

/// The two cameras of the paper's policies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cameras {
    /// The fixed front camera.
    pub front: Camera,
    /// The wrist camera.
    pub wrist: Camera,
}

/// State perturbation by random gripper motions (pipeline.md, stage 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Augmentation {
    /// Source demo frame the perturbation starts from.
    pub start_frame: usize,
    /// Random steps (one per frame).
    pub steps: usize,
    /// Translation sizes drawn from (metres).
    pub sizes: Vec<f32>,
    /// Rotation step about the gripper's z (degrees).
    pub theta_deg: f32,
    /// Probability that a step rotates instead of translating.
    pub p_rot: f32,
    /// Seed of state 0, and the stride between states.
    pub seed_base: u64,
    /// See `seed_base`.
    pub seed_stride: u64,
    /// Frames over which the gripper opens at the end (0: no release).
    pub release_frames: usize,
    /// Settling frames before the perturbation and after it.
    pub settle_before: usize,
    /// See `settle_before`.
    pub settle_after: usize,
    /// Frames held before the state is saved.
    pub hold_frames: usize,
}

/// Trajectory synthesis (pipeline.md, stage 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Warping {
    /// Nearest particles for the grasp pose.
    pub grasp_k: usize,
    /// Nearest particles during manipulation; all particles when absent.
    #[serde(default)]
    pub manipulation_k: Option<usize>,
    /// Fading of the warp.
    pub decay: Decay,
    /// The paper's fading for this task, used by the `paper` preset (`decay` when absent).
    #[serde(default)]
    pub paper_decay: Option<Decay>,
    /// Rotation restriction.
    pub rotation: RotationMode,
    /// Frames of each phase: approach, grasp, rotate back, manipulation.
    pub approach_frames: usize,
    /// See `approach_frames`.
    pub grasp_frames: usize,
    /// See `approach_frames`.
    pub rotate_frames: usize,
    /// See `approach_frames`.
    pub manipulation_frames: usize,
    /// Under the `default` preset, the approach's last `descent_frames`
    /// go straight down onto the grasp pose from this height above it (m),
    /// so the open fingers close around the object rather than sweep
    /// through it; 0 keeps the straight line of the other presets.
    #[serde(default = "default_descent_height")]
    pub descent_height: f64,
    /// See `descent_height`: frames of the descent, out of `approach_frames`.
    #[serde(default = "default_descent_frames")]
    pub descent_frames: usize,
    /// Each warp method's own options, by plugin name, passed to it as the
    /// `method` of its parameters (`[warping.methods.tps] bending = 0.2`).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub methods: std::collections::BTreeMap<String, serde_json::Map<String, serde_json::Value>>,
}

/// The descent's height when a task file gives none (m).
fn default_descent_height() -> f64 {
    0.08
}

/// The descent's frames when a task file gives none.
fn default_descent_frames() -> usize {
    40
}

impl Warping {
    /// Method `name`'s own options (empty when the task gives none).
    pub fn method_options(&self, name: &str) -> serde_json::Map<String, serde_json::Value> {
        self.methods.get(name).cloned().unwrap_or_default()
    }
}

/// The success criterion as written in a task file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SuccessSpec {
    /// See [`RopeRouting`].
    RopeRouting(RopeRouting),
    /// The particles in a named fixture's bounding box, scaled.
    ToyPacking {
        /// The rule that decides (`ours` or `released`).
        #[serde(default)]
        rule: ToyRule,
        /// The container fixture.
        fixture: String,
        /// Scale of its box (paper: 1.05).
        scale: f32,
        /// Fraction of the particles needed inside.
        min_fraction: f32,
        /// Fraction the released rule needs inside its box (default `min_fraction`).
        #[serde(default)]
        released_min_fraction: Option<f32>,
    },
    /// See [`ClothFolding`].
    ClothFolding(ClothFolding),
}

/// A success criterion ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub enum Success {
    /// Rope routing.
    RopeRouting(RopeRouting),
    /// Toy packing.
    ToyPacking(ToyPacking),
    /// Cloth folding.
    ClothFolding(ClothFolding),
}

/// A task file's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Short name (`rope`, `toy`, `cloth`).
    pub name: String,
    /// One line for people.
    pub description: String,
    /// The object file, relative to the task file.
    pub object: PathBuf,
    /// The integrator.
    #[serde(default = "default_integrator")]
    pub integrator: IntegratorKind,
    /// The table.
    #[serde(default)]
    pub table: TableSpec,
    /// Fixed fixtures.
    #[serde(default)]
    pub fixtures: Vec<FixtureSpec>,
    /// The gripper's fingers and force rule.
    #[serde(default)]
    pub gripper: GripperSpec,
    /// How the fingers and fixtures answer particles within their margin.
    #[serde(default)]
    pub contact: ContactRule,
    /// The cameras.
    pub cameras: Cameras,
    /// How the renderer draws the object.
    #[serde(default)]
    pub look: Look,
    /// State perturbation.
    pub augmentation: Augmentation,
    /// Each perturbation strategy's own parameters, by plugin name, passed to it as JSON.
    #[serde(default)]
    pub strategies: std::collections::BTreeMap<String, toml::Table>,
    /// Trajectory synthesis.
    pub warping: Warping,
    /// The success criterion.
    pub success: SuccessSpec,
    /// What a policy observes beside the robot state and the cameras.
    #[serde(default)]
    pub observation: ObservationSpec,
    /// The scene's 3D Gaussian splats, when it has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub splats: Option<SplatSpec>,
}

/// The 3D Gaussian splat files of a task's scene (3DGS PLYs; paths
/// relative to the task file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplatSpec {
    /// The background (table, floor, walls) in the world; never moved.
    pub background: PathBuf,
    /// A folder with one PLY per robot part, each in its part's frame.
    pub robot: PathBuf,
    /// The object at its rest shape, in the world; its particles carry it.
    pub object: PathBuf,
    /// Each fixture's Gaussians in its own frame, by fixture name.
    #[serde(default)]
    pub fixtures: std::collections::BTreeMap<String, PathBuf>,
}

impl SplatSpec {
    /// The same files with their paths joined to `base`.
    fn resolved(&self, base: &Path) -> Self {
        Self {
            background: base.join(&self.background),
            robot: base.join(&self.robot),
            object: base.join(&self.object),
            fixtures: self
                .fixtures
                .iter()
                .map(|(name, path)| (name.clone(), base.join(path)))
                .collect(),
        }
    }
}

/// What a policy observes of the object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationSpec {
    /// Object keypoints (`observation.environment_state`), at least 1.
    pub keypoints: usize,
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self {
            keypoints: DEFAULT_KEYPOINTS,
        }
    }
}

impl TaskSpec {
    /// The parameters plugin `name` is given: `{"augmentation": ..., "strategy": ...}`
    /// with the task's augmentation table and the plugin's own (empty if absent).
    pub fn strategy_params(&self, name: &str) -> String {
        let strategy = self.strategies.get(name).cloned().unwrap_or_default();
        serde_json::json!({
            "augmentation": self.augmentation,
            "strategy": strategy,
        })
        .to_string()
    }
}

fn default_integrator() -> IntegratorKind {
    IntegratorKind::Xpbd
}

/// A loaded, checked task.
#[derive(Clone, Debug)]
pub struct Task {
    /// What the file says.
    pub spec: TaskSpec,
    /// The object description.
    pub object: ObjectSpec,
    /// The object's body.
    pub body: Body,
    /// The success criterion.
    pub success: Success,
    /// The object keypoints a policy observes.
    pub keypoints: Keypoints,
    /// The scene's splat files, their paths resolved, when it has them.
    pub splats: Option<SplatSpec>,
}

impl Task {
    /// Reads and checks a task file: the object builds, no fixture overlaps
    /// it at rest, parameters are in range, the success criterion resolves.
    pub fn from_file(path: &Path) -> Result<Self, TaskError> {
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Read {
            path: path.into(),
            source,
        })?;
        let spec: TaskSpec = toml::from_str(&text).map_err(|source| TaskError::Parse {
            path: path.into(),
            source,
        })?;
        let invalid = |field: &str, problem: String| TaskError::Invalid {
            path: path.into(),
            field: field.into(),
            problem,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let object = ObjectSpec::from_file(&base.join(&spec.object)).map_err(|source| {
            TaskError::Object {
                path: path.into(),
                source: Box::new(source),
            }
        })?;
        let body = object.build().map_err(|source| TaskError::Object {
            path: path.into(),
            source: Box::new(source),
        })?;
        for (k, fixture) in spec.fixtures.iter().enumerate() {
            let (shape, pose) = (fixture.collider_shape(), fixture.pose());
            if let Some(i) = body
                .rest()
                .iter()
                .position(|p| shape.contains_point(&pose, *p))
            {
                return Err(invalid(
                    &format!("fixtures[{k}]"),
                    format!(
                        "fixture `{}` overlaps the object at rest (particle at {})",
                        fixture.name,
                        body.rest()[i]
                    ),
                ));
            }
        }
        let a = &spec.augmentation;
        if a.sizes.is_empty() || a.sizes.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(invalid(
                "augmentation.sizes",
                format!("{:?}: give one or more positive sizes", a.sizes),
            ));
        }
        if !(0.0..=1.0).contains(&a.p_rot) {
            return Err(invalid(
                "augmentation.p_rot",
                format!("{} is not a probability", a.p_rot),
            ));
        }
        if spec.warping.grasp_k == 0 || spec.warping.manipulation_k == Some(0) {
            return Err(invalid(
                "warping",
                "grasp_k and manipulation_k must be at least 1".into(),
            ));
        }
        let w = &spec.warping;
        if !(w.descent_height.is_finite() && w.descent_height >= 0.0) {
            return Err(invalid(
                "warping.descent_height",
                format!("{}: give a height of 0 or more (m)", w.descent_height),
            ));
        }
        if w.descent_height > 0.0 && !(1..w.approach_frames).contains(&w.descent_frames) {
            return Err(invalid(
                "warping.descent_frames",
                format!(
                    "{}: give at least 1 and fewer than approach_frames ({})",
                    w.descent_frames, w.approach_frames
                ),
            ));
        }
        if let Err(problem) = spec.gripper.check() {
            return Err(invalid("gripper", problem));
        }
        for (name, camera) in [
            ("cameras.front", &spec.cameras.front),
            ("cameras.wrist", &spec.cameras.wrist),
        ] {
            if camera.width == 0 || camera.height == 0 || !(camera.fx > 0.0 && camera.fy > 0.0) {
                return Err(invalid(
                    name,
                    "width, height, fx and fy must be positive".into(),
                ));
            }
        }
        let keypoints = spec.observation.keypoints;
        if keypoints == 0 || keypoints > body.len() {
            return Err(invalid(
                "observation.keypoints",
                format!(
                    "{keypoints}: give between 1 and the object's {} particles",
                    body.len()
                ),
            ));
        }
        let keypoints = Keypoints::farthest_point(&body, keypoints);
        let success = match &spec.success {
            SuccessSpec::RopeRouting(r) => Success::RopeRouting(r.clone()),
            SuccessSpec::ClothFolding(c) => Success::ClothFolding(c.clone()),
            SuccessSpec::ToyPacking {
                rule,
                fixture,
                scale,
                min_fraction,
                released_min_fraction,
            } => {
                let Some(container) = spec.fixtures.iter().find(|f| &f.name == fixture) else {
                    return Err(invalid(
                        "success.fixture",
                        format!("no fixture is named `{fixture}`"),
                    ));
                };
                let released_min_fraction = released_min_fraction.unwrap_or(*min_fraction);
                let valid = (0.0..=1.0).contains(min_fraction)
                    && (0.0..=1.0).contains(&released_min_fraction)
                    && scale.is_finite()
                    && *scale > 0.0;
                if !valid {
                    return Err(invalid(
                        "success",
                        "scale must be positive and min_fraction and released_min_fraction within [0, 1]"
                            .into(),
                    ));
                }
                let Some(released_box) = OrientedBox::around(&container.vertices()) else {
                    return Err(invalid(
                        "success.fixture",
                        format!("fixture `{fixture}` has no box to measure"),
                    ));
                };
                Success::ToyPacking(ToyPacking {
                    rule: *rule,
                    container: container.bounding_box(),
                    released_box,
                    released_min_fraction,
                    scale: *scale,
                    min_fraction: *min_fraction,
                })
            }
        };
        let splats = spec.splats.as_ref().map(|s| s.resolved(base));
        if let Some(named) = &spec.splats {
            let fixtures: Vec<&str> = spec.fixtures.iter().map(|f| f.name.as_str()).collect();
            if let Some(missing) = fixtures.iter().find(|f| !named.fixtures.contains_key(**f)) {
                return Err(invalid(
                    "splats.fixtures",
                    format!(
                        "fixture `{missing}` has no splat file: name one, as `{missing} = \"FILE.ply\"`"
                    ),
                ));
            }
            if let Some(unknown) = named
                .fixtures
                .keys()
                .find(|k| !fixtures.contains(&k.as_str()))
            {
                return Err(invalid(
                    "splats.fixtures",
                    format!(
                        "no fixture is named `{unknown}` (the fixtures: {})",
                        fixtures.join(", ")
                    ),
                ));
            }
        }
        Ok(Self {
            spec,
            object,
            body,
            success,
            keypoints,
            splats,
        })
    }
}
