//! Fidelity of one integrator against another on the same scenes: the
//! measures issue 14 names (a hanging object's strain and reach, a lifted
//! end's rise, a dropped object's deviation, a push, the task's
//! demonstration, `dynamics` states), each beside its bound. It is how a
//! user checks a new object or new parameters before making a dataset.

mod compare;
mod demo;
mod drop;
mod geometry;
mod hang;
mod lift;
mod measure;
mod perturb;
mod push;
mod scene;

pub use compare::{FidelityConfig, FidelityReport, SceneReport, run};
pub use measure::{Bound, Measure};
pub use scene::FidelityError;

/// The scenes, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// The object pinned at one end of its longest axis, hanging until at rest.
    Hang,
    /// Two fingers close on one end of the object and lift it 10 cm.
    Lift,
    /// The object tilted and dropped onto the table from 5 cm.
    Drop,
    /// A box sweeps through the object on the table for 60 frames.
    Push,
    /// The task's demonstration, all of it.
    Demo,
    /// States of the `dynamics` strategy, the same plan executed by each integrator.
    Perturb,
}

impl SceneKind {
    /// Every scene, in the order they are run.
    pub const ALL: [SceneKind; 6] = [
        SceneKind::Hang,
        SceneKind::Lift,
        SceneKind::Drop,
        SceneKind::Push,
        SceneKind::Demo,
        SceneKind::Perturb,
    ];

    /// The scenes made of the object alone, with no demonstration or plugin.
    pub const OBJECT_ONLY: [SceneKind; 4] = [
        SceneKind::Hang,
        SceneKind::Lift,
        SceneKind::Drop,
        SceneKind::Push,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Hang => "hang",
            SceneKind::Lift => "lift",
            SceneKind::Drop => "drop",
            SceneKind::Push => "push",
            SceneKind::Demo => "demo",
            SceneKind::Perturb => "perturb",
        }
    }
}

impl crate::names::Named for SceneKind {
    const ALL: &'static [Self] = &SceneKind::ALL;

    fn name(self) -> &'static str {
        SceneKind::name(self)
    }

    fn help(self) -> &'static str {
        match self {
            SceneKind::Hang => {
                "The object pinned at one end of its longest axis, hanging until at rest"
            }
            SceneKind::Lift => "Two fingers close on one end of the object and lift it 10 cm",
            SceneKind::Drop => "The object tilted and dropped onto the table from 5 cm",
            SceneKind::Push => "A box sweeps through the object on the table for 60 frames",
            SceneKind::Demo => "The task's demonstration, all of it",
            SceneKind::Perturb => {
                "States of the `dynamics` strategy, the same plan executed by each integrator"
            }
        }
    }
}

/// `scenes` without `lift` when the fingers do not open around `body`.
pub fn allowed_scenes(body: &crate::sim::body::Body, scenes: &[SceneKind]) -> Vec<SceneKind> {
    let lift = lift::fits(body);
    scenes
        .iter()
        .copied()
        .filter(|s| lift || *s != SceneKind::Lift)
        .collect()
}
