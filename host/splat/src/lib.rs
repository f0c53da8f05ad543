//! A 3D Gaussian splatting renderer on the CPU, after the reference
//! rasteriser of Kerbl et al. (2023): the 3DGS PLY file, each Gaussian's
//! EWA projection with the 0.3-pixel low-pass, 16 x 16 tiles sorted by
//! depth, front-to-back alpha blending with the reference's alpha floor and
//! transmittance cut-off, SH colour in the view direction, depth, and a
//! rasterised layer (meshes) that shares the depth test. Threads over
//! tiles, SIMD over pixels; the same bytes on any thread count.

pub mod blend;
pub mod camera;
pub mod gaussians;
pub mod motion;
#[cfg(test)]
mod moved_view;
pub mod ply;
pub mod project;
pub mod render;
pub mod rigid;
pub mod sh;
pub mod sh_rotation;
pub mod synthetic;

pub use camera::{Camera, CameraError, CameraFile};
pub use gaussians::Gaussians;
pub use ply::{PlyError, Repairs, read_ply, write_ply};
pub use render::{Backdrop, RenderSettings, SplatImage, StageTimes, render, render_timed};
