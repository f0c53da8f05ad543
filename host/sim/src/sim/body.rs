//! A deformable body: its rest configuration, masses, springs and material.
//! What moves (positions, velocities) lives in [`ParticleState`].

use glam::Vec3;
use thiserror::Error;

use super::block_pairs::BlockPairs;
use super::material::{Material, SpringParams};
use super::spatial_sort::morton_order;
use super::springs::{Incidence, SpringColouring, Springs, neighbour_pairs};

/// Why a body could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum BodyError {
    /// The body has no particles.
    #[error("the body has no particles")]
    Empty,
    /// A position is NaN or infinite.
    #[error("particle {index} has a non-finite position {value:?}")]
    NonFinitePosition {
        /// The particle, in the order given.
        index: usize,
        /// Its coordinates.
        value: [f32; 3],
    },
    /// A mass is zero, negative or not finite.
    #[error("particle {index} has mass {value}; masses must be finite and positive")]
    BadMass {
        /// The particle, in the order given.
        index: usize,
        /// The mass given.
        value: f32,
    },
    /// Two arrays that must be of one length are not.
    #[error("{what} has {found} entries but {expected} were expected")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        found: usize,
    },
    /// A spring names a particle that does not exist.
    #[error("spring {spring} joins particle {index}, but the body has only {particles} particles")]
    SpringIndexOutOfRange {
        /// The spring, in the order given.
        spring: usize,
        /// The particle index it names.
        index: u32,
        /// Number of particles.
        particles: usize,
    },
    /// A spring joins a particle to itself or two particles at the same place.
    #[error(
        "spring {spring} joins particles {a} and {b}, which are {length} m apart at rest; a spring needs a rest length of at least {min} m"
    )]
    ZeroLengthSpring {
        /// The spring, in the order given.
        spring: usize,
        /// First particle.
        a: u32,
        /// Second particle.
        b: u32,
        /// Their distance at rest.
        length: f32,
        /// The smallest rest length allowed.
        min: f32,
    },
    /// Two springs join the same pair of particles.
    #[error("spring {spring} joins particles {a} and {b}, as spring {first} already does")]
    DuplicateSpring {
        /// The repeated spring, in the order given.
        spring: usize,
        /// The earlier spring on the same pair.
        first: usize,
        /// First particle.
        a: u32,
        /// Second particle.
        b: u32,
    },
    /// A stiffness is negative or not finite.
    #[error("spring {spring} has stiffness {value}; stiffness must be finite and not negative")]
    BadStiffness {
        /// The spring, in the order given.
        spring: usize,
        /// The stiffness given.
        value: f32,
    },
    /// A pinned particle does not exist.
    #[error("cannot pin particle {index}: the body has only {particles} particles")]
    PinOutOfRange {
        /// The particle index given.
        index: u32,
        /// Number of particles.
        particles: usize,
    },
    /// A build parameter is out of range.
    #[error("{name} is {value}, but it must be {expected}")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f32,
        /// What it must be.
        expected: &'static str,
    },
    /// No pair of particles was close enough to get a spring.
    #[error(
        "no two particles are within the spring radius {radius} m of each other: the body would fall apart (raise the radius or sample the shape more densely)"
    )]
    NoSprings {
        /// The spring radius used.
        radius: f32,
    },
}

/// A body given as arrays, as a user brings a calibrated object.
#[derive(Clone, Debug, Default)]
pub struct BodyArrays {
    /// Rest positions (metres).
    pub positions: Vec<Vec3>,
    /// Per-particle masses; all 1 when absent, as in PhysTwin.
    pub masses: Option<Vec<f32>>,
    /// Springs as particle index pairs; built from `spring_params` when absent.
    pub springs: Option<Vec<[u32; 2]>>,
    /// Per-spring stiffness Y (not its log); `spring_params.stiffness` when absent.
    pub stiffness: Option<Vec<f32>>,
}

/// The fixed part of a deformable body. Particles are stored in spatial
/// (Morton) order; `original_index` maps back to the order they were given in.
#[derive(Clone, Debug)]
pub struct Body {
    rest: Vec<Vec3>,
    mass: Vec<f32>,
    inv_mass: Vec<f32>,
    springs: Springs,
    stiffness: Vec<f32>,
    inv_rest_length: Vec<f32>,
    incidence: Incidence,
    colouring: SpringColouring,
    block_pairs: BlockPairs,
    original_index: Vec<u32>,
    material: Material,
}

/// Positions and velocities of a body's particles, in the body's storage order.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleState {
    /// Positions (metres).
    pub x: Vec<Vec3>,
    /// Velocities (m/s).
    pub v: Vec<Vec3>,
}

impl ParticleState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Kinetic energy 0.5 sum m v^2 (J), summed in a fixed order.
    pub fn kinetic_energy(&self, body: &Body) -> f64 {
        self.v
            .iter()
            .zip(&body.mass)
            .map(|(v, m)| 0.5 * *m as f64 * v.length_squared() as f64)
            .sum()
    }

    /// Whether every position and velocity is finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().chain(&self.v).all(|p| p.is_finite())
    }
}

fn check_positions(positions: &[Vec3]) -> Result<(), BodyError> {
    if positions.is_empty() {
        return Err(BodyError::Empty);
    }
    match positions.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(BodyError::NonFinitePosition {
            index,
            value: positions[index].to_array(),
        }),
        None => Ok(()),
    }
}

/// The most neighbours a particle's springs may be searched among (each
/// search holds that many candidates).
pub const MAX_NEIGHBOURS: usize = 1000;

fn check_spring_params(params: &SpringParams) -> Result<(), BodyError> {
    let bad = |name, value, expected| {
        Err(BodyError::BadParameter {
            name,
            value,
            expected,
        })
    };
    if !(params.radius.is_finite() && params.radius > 0.0) {
        return bad("spring radius", params.radius, "finite and positive");
    }
    if !(2..=MAX_NEIGHBOURS).contains(&params.max_neighbours) {
        return bad(
            "max_neighbours",
            params.max_neighbours as f32,
            "from 2 (the particle itself and one neighbour) to 1000",
        );
    }
    if !(params.stiffness.is_finite() && params.stiffness >= 0.0) {
        return bad(
            "spring stiffness",
            params.stiffness,
            "finite and not negative",
        );
    }
    if !(params.min_rest_length.is_finite() && params.min_rest_length >= 0.0) {
        return bad(
            "min_rest_length",
            params.min_rest_length,
            "finite and not negative",
        );
    }
    Ok(())
}

fn check_material(m: &Material) -> Result<(), BodyError> {
    let fields = [
        ("dashpot", m.dashpot),
        ("drag", m.drag),
        ("collision_dist", m.collision_dist),
        ("self_elasticity", m.self_elasticity),
        ("self_friction", m.self_friction),
        ("ground_elasticity", m.ground_elasticity),
        ("ground_friction", m.ground_friction),
    ];
    for (name, value) in fields {
        if !(value.is_finite() && value >= 0.0) {
            return Err(BodyError::BadParameter {
                name,
                value,
                expected: "finite and not negative",
            });
        }
    }
    Ok(())
}

/// Checks user springs and returns them as sorted (a < b) pairs with their
/// stiffness, in the order given.
fn check_springs(
    positions: &[Vec3],
    pairs: &[[u32; 2]],
    stiffness: &[f32],
    min_rest_length: f32,
) -> Result<(), BodyError> {
    let n = positions.len();
    let mut seen = std::collections::HashMap::with_capacity(pairs.len());
    for (spring, &[a, b]) in pairs.iter().enumerate() {
        for index in [a, b] {
            if index as usize >= n {
                return Err(BodyError::SpringIndexOutOfRange {
                    spring,
                    index,
                    particles: n,
                });
            }
        }
        let length = positions[a as usize].distance(positions[b as usize]);
        if a == b || length <= min_rest_length {
            return Err(BodyError::ZeroLengthSpring {
                spring,
                a,
                b,
                length,
                min: min_rest_length,
            });
        }
        if let Some(&first) = seen.get(&(a.min(b), a.max(b))) {
            return Err(BodyError::DuplicateSpring {
                spring,
                first,
                a,
                b,
            });
        }
        seen.insert((a.min(b), a.max(b)), spring);
        let y = stiffness[spring];
        if !(y.is_finite() && y >= 0.0) {
            return Err(BodyError::BadStiffness { spring, value: y });
        }
    }
    Ok(())
}

impl Body {
    /// Builds a body from rest positions, with springs found by radius and
    /// nearest-neighbour search and every mass 1.
    pub fn from_rest_positions(
        positions: &[Vec3],
        params: &SpringParams,
        material: Material,
    ) -> Result<Self, BodyError> {
        Self::from_arrays(
            BodyArrays {
                positions: positions.to_vec(),
                ..BodyArrays::default()
            },
            params,
            material,
        )
    }

    /// Builds a body from arrays. Missing springs are built from `params`;
    /// everything given is checked and errors name the offending entry.
    pub fn from_arrays(
        arrays: BodyArrays,
        params: &SpringParams,
        material: Material,
    ) -> Result<Self, BodyError> {
        check_positions(&arrays.positions)?;
        check_spring_params(params)?;
        check_material(&material)?;
        let n = arrays.positions.len();
        let masses = arrays.masses.unwrap_or_else(|| vec![1.0; n]);
        if masses.len() != n {
            return Err(BodyError::LengthMismatch {
                what: "masses",
                expected: n,
                found: masses.len(),
            });
        }
        if let Some(index) = masses.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
            return Err(BodyError::BadMass {
                index,
                value: masses[index],
            });
        }
        let given_springs = arrays.springs.is_some();
        let pairs = match arrays.springs {
            Some(pairs) => pairs,
            None => neighbour_pairs(&arrays.positions, params),
        };
        if pairs.is_empty() {
            return Err(BodyError::NoSprings {
                radius: params.radius,
            });
        }
        let stiffness = match arrays.stiffness {
            Some(s) if s.len() != pairs.len() => {
                return Err(BodyError::LengthMismatch {
                    what: "stiffness",
                    expected: pairs.len(),
                    found: s.len(),
                });
            }
            Some(s) => s,
            None => vec![params.stiffness; pairs.len()],
        };
        if given_springs || stiffness.iter().any(|y| !(y.is_finite() && *y >= 0.0)) {
            check_springs(
                &arrays.positions,
                &pairs,
                &stiffness,
                params.min_rest_length,
            )?;
        }

        // Store particles in spatial order and renumber the springs to match.
        let order = morton_order(&arrays.positions);
        let mut slot_of = vec![0u32; n];
        for (slot, &i) in order.iter().enumerate() {
            slot_of[i as usize] = slot as u32;
        }
        let rest: Vec<Vec3> = order
            .iter()
            .map(|&i| arrays.positions[i as usize])
            .collect();
        let mass: Vec<f32> = order.iter().map(|&i| masses[i as usize]).collect();
        let mut renumbered: Vec<([u32; 2], f32)> = pairs
            .iter()
            .zip(&stiffness)
            .map(|(&[a, b], &y)| {
                let (a, b) = (slot_of[a as usize], slot_of[b as usize]);
                ([a.min(b), a.max(b)], y)
            })
            .collect();
        renumbered.sort_unstable_by_key(|(pair, _)| *pair);
        let mut springs = Springs::default();
        for ([a, b], y) in renumbered {
            springs.a.push(a);
            springs.b.push(b);
            springs
                .rest_length
                .push(rest[a as usize].distance(rest[b as usize]));
            springs.log_stiffness.push(y.ln());
        }
        let incidence = Incidence::new(n, &springs);
        let stiffness = springs.stiffness();
        let colouring = SpringColouring::new(n, &springs, &stiffness, incidence.max_degree());
        Ok(Self {
            block_pairs: BlockPairs::new(&rest, material.rest_exclusion_radius()),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            stiffness,
            inv_rest_length: springs.rest_length.iter().map(|l| 1.0 / l).collect(),
            rest,
            mass,
            springs,
            incidence,
            colouring,
            original_index: order,
            material,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.rest.len()
    }

    /// Whether the body has no particles (never true for a built body).
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// Rest positions, in storage order.
    pub fn rest(&self) -> &[Vec3] {
        &self.rest
    }

    /// Particle masses.
    pub fn mass(&self) -> &[f32] {
        &self.mass
    }

    /// Particle inverse masses (zero for pinned particles).
    pub fn inv_mass(&self) -> &[f32] {
        &self.inv_mass
    }

    /// The springs.
    pub fn springs(&self) -> &Springs {
        &self.springs
    }

    /// Spring stiffness Y, clamped, derived from `springs().log_stiffness`.
    pub fn stiffness(&self) -> &[f32] {
        &self.stiffness
    }

    /// 1 / rest length of every spring, derived from `springs().rest_length`.
    pub fn inv_rest_length(&self) -> &[f32] {
        &self.inv_rest_length
    }

    /// Per-particle spring lists.
    pub fn incidence(&self) -> &Incidence {
        &self.incidence
    }

    /// Springs grouped so that no group shares a particle.
    pub fn colouring(&self) -> &SpringColouring {
        &self.colouring
    }

    /// The pairs of particle blocks that may hold self-collision candidates.
    pub fn block_pairs(&self) -> &BlockPairs {
        &self.block_pairs
    }

    /// `original_index()[k]` is the index, in the order first given, of the particle stored at `k`.
    pub fn original_index(&self) -> &[u32] {
        &self.original_index
    }

    /// `slots_by_original()[i]` is where the particle first given at `i` is stored.
    pub fn slots_by_original(&self) -> Vec<usize> {
        let mut slot_of = vec![0usize; self.len()];
        for (slot, &i) in self.original_index.iter().enumerate() {
            slot_of[i as usize] = slot;
        }
        slot_of
    }

    /// The material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// The body at rest: rest positions, zero velocity.
    pub fn rest_state(&self) -> ParticleState {
        ParticleState {
            x: self.rest.clone(),
            v: vec![Vec3::ZERO; self.len()],
        }
    }

    /// A state at `positions` given in the original particle order, at rest
    /// in velocity. Springs and rest lengths stay those of the rest shape.
    pub fn state_from_original_order(
        &self,
        positions: &[Vec3],
    ) -> Result<ParticleState, BodyError> {
        if positions.len() != self.len() {
            return Err(BodyError::LengthMismatch {
                what: "positions",
                expected: self.len(),
                found: positions.len(),
            });
        }
        check_positions(positions)?;
        let x = self
            .original_index
            .iter()
            .map(|&i| positions[i as usize])
            .collect();
        Ok(ParticleState {
            x,
            v: vec![Vec3::ZERO; self.len()],
        })
    }

    /// Pins particles (given in the original order) in place: they get zero
    /// inverse mass, so nothing moves them, as if held by an unseen clamp.
    pub fn pin(&mut self, original: &[u32]) -> Result<(), BodyError> {
        let n = self.len();
        let slot_of = self.slots_by_original();
        for &i in original {
            if i as usize >= n {
                return Err(BodyError::PinOutOfRange {
                    index: i,
                    particles: n,
                });
            }
            self.inv_mass[slot_of[i as usize]] = 0.0;
        }
        Ok(())
    }

    /// Whether the particle stored at `i` is pinned.
    #[inline]
    pub fn is_pinned(&self, i: usize) -> bool {
        self.inv_mass[i] == 0.0
    }

    /// Positions of `state` in the original particle order, as plain arrays
    /// (the form files and plugins use).
    pub fn arrays_in_original_order(&self, state: &ParticleState) -> Vec<[f32; 3]> {
        self.positions_in_original_order(state)
            .iter()
            .map(|p| p.to_array())
            .collect()
    }

    /// Positions of `state` in the original particle order.
    pub fn positions_in_original_order(&self, state: &ParticleState) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; self.len()];
        for (slot, &i) in self.original_index.iter().enumerate() {
            out[i as usize] = state.x[slot];
        }
        out
    }
}
