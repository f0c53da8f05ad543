//! deformgen's simulator, the lowest layer of the host: deformable bodies
//! of particles and springs against rigid fixtures (`sim`), the arm and
//! its gripper (`robot`), the files both read and write (`io`), and the
//! error report every layer shares (`error`). It knows nothing of tasks,
//! plugins or datasets; the `deformgen` crate re-exports its modules.

pub mod error;
pub mod io;
pub mod names;
pub mod robot;
pub mod sim;
