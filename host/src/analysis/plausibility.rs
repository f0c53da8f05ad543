//! How physically plausible a state is, measured (the paper's Table 2):
//! spring strain, particles closer than the collision distance that were
//! not neighbours at rest, penetration into the table and the fixtures, and
//! the kinetic energy left after settling.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::strain::Strains;
use crate::sim::body::{Body, ParticleState};
use crate::sim::fixture::FixtureSpec;
use crate::sim::self_collision::Candidates;

/// The measures of one state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plausibility {
    /// Largest |L / L0 - 1| over the springs.
    pub max_strain: f32,
    /// Its 99th percentile.
    pub p99_strain: f32,
    /// Pairs closer than the collision distance, not within the rest exclusion radius at rest.
    pub close_pairs: usize,
    /// Deepest particle below the table top (metres, 0 if none).
    pub table_penetration: f32,
    /// Deepest particle inside a fixture (metres, 0 if none).
    pub fixture_penetration: f32,
    /// Kinetic energy (J, particle masses in kg).
    pub kinetic_energy: f64,
}

/// The bounds a plausible state keeps, stated once for every strategy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Largest 99th-percentile strain.
    pub p99_strain: f32,
    /// Largest strain.
    pub max_strain: f32,
    /// Most close pairs, as a fraction of the particles.
    pub close_pair_fraction: f32,
    /// Deepest penetration into the table or a fixture (metres).
    pub penetration: f32,
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            p99_strain: 0.15,
            max_strain: 1.0,
            close_pair_fraction: 0.01,
            penetration: 0.002,
        }
    }
}

impl Plausibility {
    /// Measures `state` of `body` against the table at `table_height` and `fixtures`.
    pub fn measure(
        body: &Body,
        state: &ParticleState,
        table_height: f32,
        fixtures: &[FixtureSpec],
    ) -> Self {
        let x = &state.x;
        let strains = Strains::of(body, state);
        let limit_sq = body.material().collision_dist.powi(2);
        let candidates = Candidates::build(body, x);
        let close_pairs = (0..x.len())
            .map(|i| {
                candidates
                    .of(i)
                    .iter()
                    .filter(|&&j| {
                        (j as usize) > i && x[i].distance_squared(x[j as usize]) < limit_sq
                    })
                    .count()
            })
            .sum();
        let table_penetration = x.iter().map(|p| table_height - p.z).fold(0.0f32, f32::max);
        let shapes: Vec<_> = fixtures
            .iter()
            .map(|f| (f.collider_shape(), f.pose()))
            .collect();
        let fixture_penetration = x
            .iter()
            .flat_map(|p| {
                shapes
                    .iter()
                    .map(move |(shape, pose)| depth(shape, pose, *p))
            })
            .fold(0.0f32, f32::max);
        Self {
            max_strain: strains.max,
            p99_strain: strains.p99,
            close_pairs,
            table_penetration,
            fixture_penetration,
            kinetic_energy: state.kinetic_energy(body),
        }
    }

    /// Whether every measure is within `bounds` (for `particles` particles).
    pub fn within(&self, bounds: &Bounds, particles: usize) -> bool {
        self.p99_strain <= bounds.p99_strain
            && self.max_strain <= bounds.max_strain
            && self.close_pairs as f32 <= bounds.close_pair_fraction * particles as f32
            && self.table_penetration <= bounds.penetration
            && self.fixture_penetration <= bounds.penetration
    }
}

/// How deep `p` is inside `shape` at `pose` (0 outside).
fn depth(shape: &rapier3d::geometry::SharedShape, pose: &rapier3d::math::Pose, p: Vec3) -> f32 {
    let projection = shape.project_point(pose, p, false);
    if projection.is_inside {
        p.distance(projection.point)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::{Material, SpringParams};
    use crate::sim::shape::{Placement, ShapeSpec};

    fn rope() -> Body {
        let shape = ShapeSpec::Rope {
            length: 0.1,
            radius: 0.01,
            spacing: 0.005,
        };
        let placement = Placement {
            position: [0.4, 0.0, 0.0],
            ..Placement::default()
        };
        let points = shape.sample(&placement).unwrap();
        Body::from_rest_positions(&points, &SpringParams::default(), Material::default()).unwrap()
    }

    #[test]
    fn the_rest_state_is_plausible_and_a_torn_sunk_folded_one_is_not() {
        let body = rope();
        let rest = body.rest_state();
        let fixtures = [FixtureSpec::paper_clip()];
        let at_rest = Plausibility::measure(&body, &rest, 0.0, &fixtures);
        assert_eq!(at_rest.max_strain, 0.0);
        assert_eq!(at_rest.close_pairs, 0);
        assert_eq!(at_rest.table_penetration, 0.0);
        assert_eq!(at_rest.fixture_penetration, 0.0);
        assert!(at_rest.within(&Bounds::default(), body.len()));

        let mut bad = rest.clone();
        let low = (0..body.len())
            .min_by(|&a, &b| rest.x[a].z.total_cmp(&rest.x[b].z))
            .unwrap();
        bad.x[low].z = -0.01;
        // Two far-apart particles brought together, as if the rope folded onto itself.
        let (first, last) = (
            (0..body.len())
                .min_by(|&a, &b| rest.x[a].x.total_cmp(&rest.x[b].x))
                .unwrap(),
            (0..body.len())
                .max_by(|&a, &b| rest.x[a].x.total_cmp(&rest.x[b].x))
                .unwrap(),
        );
        bad.x[last] = bad.x[first] + Vec3::new(0.001, 0.0, 0.0);
        bad.v[1] = Vec3::new(1.0, 0.0, 0.0);
        let measured = Plausibility::measure(&body, &bad, 0.0, &fixtures);
        assert!((measured.table_penetration - 0.01).abs() < 1e-6);
        assert!(measured.close_pairs >= 1);
        assert!(measured.max_strain > 1.0);
        assert!((measured.kinetic_energy - 0.5 * body.mass()[1] as f64).abs() < 1e-6);
        assert!(!measured.within(&Bounds::default(), body.len()));

        let mut inside = rest;
        inside.x[5] = Vec3::new(0.62 - 0.0175 - 0.0025, 0.05, 0.01);
        let measured = Plausibility::measure(&body, &inside, 0.0, &fixtures);
        assert!(
            (measured.fixture_penetration - 0.0025).abs() < 1e-4,
            "{measured:?}"
        );
    }
}
