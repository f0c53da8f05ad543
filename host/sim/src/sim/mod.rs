//! The deformable-body simulator: particles and springs (PhysTwin's model),
//! two integrators behind one trait, and the rigid world in rapier3d.

pub mod block_pairs;
pub mod body;
pub mod clearance;
pub mod contact;
pub mod fixture;
pub mod hull;
pub mod integrator;
pub mod material;
pub mod object;
pub mod parallel;
pub mod particle_file;
pub mod phystwin;
pub mod projective;
pub mod push_scene;
pub mod rigid_world;
pub mod self_collision;
pub mod shape;
pub mod simd;
pub mod simulator;
pub mod spatial_sort;
pub mod spring_kernel;
pub mod springs;
pub mod xpbd;
