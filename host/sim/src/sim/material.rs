//! Material and contact parameters, with the defaults of PhysTwin's model.

use serde::{Deserialize, Serialize};

/// How the springs of a body are built from its rest configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpringParams {
    /// Neighbours further apart than this at rest get no spring (metres).
    pub radius: f32,
    /// At most this many nearest neighbours per particle, the particle itself included.
    pub max_neighbours: usize,
    /// Initial stiffness Y of every spring (force per unit strain).
    pub stiffness: f32,
    /// Pairs closer than this at rest get no spring (metres).
    pub min_rest_length: f32,
}

impl Default for SpringParams {
    fn default() -> Self {
        Self {
            radius: 0.02,
            max_neighbours: 30,
            stiffness: 3.0e4,
            min_rest_length: 1.0e-4,
        }
    }
}

/// The material of a deformable body: damping and self-contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Dashpot coefficient along each spring (force per unit relative speed).
    pub dashpot: f32,
    /// Velocity drag rate (1/s): velocities decay as exp(-drag t).
    pub drag: f32,
    /// Whether particles collide with each other.
    pub self_collision: bool,
    /// Particles closer than this collide (metres).
    pub collision_dist: f32,
    /// Restitution of particle-particle contacts.
    pub self_elasticity: f32,
    /// Friction of particle-particle contacts.
    pub self_friction: f32,
    /// Restitution of contact with the table top.
    pub ground_elasticity: f32,
    /// Friction of contact with the table top.
    pub ground_friction: f32,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            dashpot: 100.0,
            drag: 3.0,
            self_collision: false,
            collision_dist: 0.005,
            self_elasticity: 0.5,
            self_friction: 0.3,
            ground_elasticity: 0.5,
            ground_friction: 0.3,
        }
    }
}

impl Material {
    /// Pairs of particles closer than this at rest never collide with each other.
    pub fn rest_exclusion_radius(&self) -> f32 {
        5.0 * self.collision_dist
    }

    /// Radius of the self-collision candidate search, rebuilt once per frame.
    pub fn candidate_radius(&self) -> f32 {
        5.0 * self.collision_dist
    }
}

/// How a particle within a collider's margin is answered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactRule {
    /// Ours: restitution and friction for particles approaching the
    /// surface; a penetrating one is pushed out to the surface.
    #[default]
    Ours,
    /// Real2Sim-Eval's mesh contact: restitution and friction for every
    /// particle within the margin, moving away or not, and the predicted
    /// position pushed out to exactly the margin.
    Released,
}

/// How particles meet one rigid collider.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactMaterial {
    /// Restitution of the contact.
    pub elasticity: f32,
    /// Coulomb friction coefficient of the contact.
    pub friction: f32,
    /// Particles within this distance of the surface are in contact (metres).
    pub margin: f32,
    /// The response to a particle within the margin.
    #[serde(default)]
    pub rule: ContactRule,
    /// When set, only contacts whose normal is within 45 degrees of this
    /// direction (in the collider's own frame) count toward its reported
    /// force: a finger's inner face.
    #[serde(default)]
    pub force_face: Option<[f32; 3]>,
}

impl ContactMaterial {
    /// The gripper fingers of Real2Sim-Eval: no bounce, full friction, 5 mm margin.
    pub const FINGER: Self = Self {
        elasticity: 0.0,
        friction: 1.0,
        margin: 0.005,
        rule: ContactRule::Ours,
        force_face: None,
    };
    /// Static fixtures (clip, container): the table's bounce and friction, 1 mm margin.
    pub const FIXTURE: Self = Self {
        elasticity: 0.5,
        friction: 0.3,
        margin: 0.001,
        rule: ContactRule::Ours,
        force_face: None,
    };

    /// The same material answering contacts by `rule`.
    pub fn with_rule(self, rule: ContactRule) -> Self {
        Self { rule, ..self }
    }
}

/// Gravity of the paper's simulator (m/s^2, z up).
pub const GRAVITY: [f32; 3] = [0.0, 0.0, -9.8];
