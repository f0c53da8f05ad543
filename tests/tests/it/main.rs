//! End-to-end tests of the simulator, the tasks and the bundled assets,
//! one module a concern, linked into one binary. Run one module's tests
//! with `cargo test -p deformgen-tests --test it MODULE::`.

mod body_errors;
mod demos;
mod object_files;
mod robot_gripper;
mod sim_determinism;
mod sim_double_update;
mod sim_fidelity;
mod sim_grasp;
mod sim_projective;
mod sim_rest;
mod sim_self_collision;
mod task_files;
