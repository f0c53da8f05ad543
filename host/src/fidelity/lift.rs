//! The lift scene: two fingers close across one end of the object (3 cm in
//! from its tip along the long axis) and lift it 10 cm; the grasped part's
//! rise is compared. Grasping is contact and friction, as everywhere.

use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;

use super::geometry::Frame;
use super::measure::{Bound, Measure};
use super::scene::{FidelityError, simulate};
use crate::sim::body::Body;
use crate::sim::material::ContactMaterial;
use crate::sim::rigid_world::{RigidWorld, TableSpec};
use crate::sim::simulator::SimulatorConfig;

/// Finger half extents: along the long axis, across (thickness), up.
const FINGER: Vec3 = Vec3::new(0.01, 0.0025, 0.01);
/// Where the fingers close, in from the object's tip (metres).
const INSET: f32 = 0.03;
/// Particles this close to the fingers' plane count as grasped (metres).
const GRASP_BAND: f32 = 0.008;
/// The widest object the fingers open around (metres).
pub const MAX_WIDTH: f32 = 0.06;
/// The fingers' opening beyond the object's half width (metres).
const CLEARANCE: f32 = 0.014;
/// How far the fingers lift (metres).
const LIFT: f32 = 0.1;
/// Frames closing, lifting and holding.
const PHASES: [usize; 3] = [15, 30, 15];

/// The object's end where the fingers close: the particles they grasp and
/// the span those cover across the long axis.
struct End {
    /// Along the long axis, where the fingers close.
    at: f32,
    section: Vec<usize>,
    lo: f32,
    hi: f32,
}

impl End {
    fn of(body: &Body, frame: &Frame) -> Self {
        let at = frame.start() + INSET;
        let section: Vec<usize> = (0..body.len())
            .filter(|&i| (frame.along(body.rest()[i]) - at).abs() < GRASP_BAND)
            .collect();
        let (lo, hi) = section.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &i| {
            let c = frame.across(body.rest()[i]);
            (lo.min(c), hi.max(c))
        });
        Self {
            at,
            section,
            lo,
            hi,
        }
    }

    fn width(&self) -> f32 {
        self.hi - self.lo
    }

    fn fits(&self) -> bool {
        !self.section.is_empty() && self.width() <= MAX_WIDTH
    }
}

/// Whether the fingers open around `body`'s end.
pub fn fits(body: &Body) -> bool {
    End::of(body, &Frame::of(body.rest())).fits()
}

/// Lifts one end of `body` with `config`; returns the grasped part's rise (metres).
pub fn run(body: &Body, config: SimulatorConfig) -> Result<f64, FidelityError> {
    let frame = Frame::of(body.rest());
    let end = End::of(body, &frame);
    if !end.fits() {
        return Err(FidelityError::Scene {
            scene: "lift",
            why: format!(
                "the fingers open around at most {:.0} cm and the object is {:.1} cm wide at its end; \
                 this scene is for ropes and other narrow objects",
                100.0 * MAX_WIDTH,
                100.0 * end.width()
            ),
        });
    }
    let End {
        at,
        section,
        lo,
        hi,
    } = end;
    let width = hi - lo;
    let (zlo, zhi) = section.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &i| {
        (lo.min(body.rest()[i].z), hi.max(body.rest()[i].z))
    });
    let middle = 0.5 * (lo + hi);
    let centre_z = 0.5 * (zlo + zhi);
    let rotation = if frame.long == Vec3::X {
        glam::Quat::IDENTITY
    } else {
        glam::Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)
    };
    // An inner face `gap` from the middle line, on `side`, raised by `lift`.
    let pose = |side: f32, gap: f32, lift: f32| {
        let across = middle + side * (gap + FINGER.y);
        Pose::from_parts(
            at * frame.long + across * frame.cross + Vec3::Z * (centre_z + lift),
            rotation,
        )
    };
    let open = 0.5 * width + CLEARANCE;
    // Closed: the inner faces 1 mm outside the object; the 5 mm contact margin squeezes it by 4 mm a side.
    let closed = 0.5 * width + 0.001;
    let mut world = RigidWorld::new(&TableSpec::default());
    let shape = SharedShape::cuboid(FINGER.x, FINGER.y, FINGER.z);
    let mut fingers = Vec::new();
    for side in [1.0f32, -1.0] {
        let id = world
            .add_kinematic(
                "finger",
                shape.clone(),
                pose(side, open, 0.0),
                ContactMaterial::FINGER,
            )
            .map_err(|e| FidelityError::Scene {
                scene: "lift",
                why: e.to_string(),
            })?;
        fingers.push((id, side));
    }
    let mut state = body.rest_state();
    let centroid = |x: &[Vec3]| section.iter().map(|&i| x[i]).sum::<Vec3>() / section.len() as f32;
    let start = centroid(&state.x);
    let [closing, lifting, holding] = PHASES;
    let drive = |frame: usize, world: &mut RigidWorld| {
        let t = (frame + 1) as f32;
        let gap = open + (closed - open) * (t / closing as f32).min(1.0);
        let lift = LIFT * ((t - closing as f32) / lifting as f32).clamp(0.0, 1.0);
        for &(id, side) in &fingers {
            // The fingers are kinematic and their poses finite: this cannot fail.
            world
                .set_kinematic_target(id, pose(side, gap, lift))
                .expect("fingers are kinematic");
        }
    };
    let frames = closing + lifting + holding;
    simulate(
        "lift",
        config,
        body,
        &mut state,
        &mut world,
        frames,
        drive,
        |_, _| {},
    )?;
    Ok((centroid(&state.x).z - start.z) as f64)
}

/// The grasped part's rise within 10 % of the reference's.
pub fn compare(candidate: f64, reference: f64) -> Vec<Measure> {
    vec![Measure::new(
        "grasped part's rise for a 10 cm lift (m)",
        candidate,
        reference,
        Bound::Relative(0.10),
    )]
}
