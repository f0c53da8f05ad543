//! A set of 3D Gaussians as the renderer reads them: activated values
//! (linear scales, unit rotations, opacities in 0..1) and each one's
//! spherical-harmonic colour coefficients.

use glam::{Quat, Vec3};

/// The highest spherical-harmonic degree the renderer evaluates.
pub const MAX_SH_DEGREE: usize = 3;

/// Coefficients per colour channel of SH degree `degree`: (degree + 1)^2.
pub const fn coefficients(degree: usize) -> usize {
    (degree + 1) * (degree + 1)
}

/// 3D Gaussians, one entry per Gaussian in each vector.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Gaussians {
    /// Centres, in world coordinates (metres).
    pub positions: Vec<Vec3>,
    /// Standard deviations along the Gaussian's own axes (metres).
    pub scales: Vec<Vec3>,
    /// Rotations of the Gaussian's axes, unit quaternions.
    pub rotations: Vec<Quat>,
    /// Opacities, in 0..1.
    pub opacities: Vec<f32>,
    /// SH colour coefficients: Gaussian by Gaussian, coefficient by
    /// coefficient, red, green and blue; [`coefficients`] of `degree` each.
    pub sh: Vec<f32>,
    /// The SH degree, 0 to [`MAX_SH_DEGREE`].
    pub degree: usize,
}

impl Gaussians {
    /// No Gaussians, of SH degree `degree`.
    pub fn new(degree: usize) -> Self {
        Self {
            degree,
            ..Self::default()
        }
    }

    /// How many Gaussians.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Floats of SH coefficients per Gaussian (three channels).
    pub fn sh_stride(&self) -> usize {
        3 * coefficients(self.degree)
    }

    /// The SH coefficients of Gaussian `i`.
    pub fn sh_of(&self, i: usize) -> &[f32] {
        let stride = self.sh_stride();
        &self.sh[i * stride..(i + 1) * stride]
    }

    /// Adds a Gaussian; `sh` holds its coefficients as [`Self::sh`] does.
    ///
    /// # Panics
    /// If `sh` is not [`Self::sh_stride`] long.
    pub fn push(&mut self, position: Vec3, scale: Vec3, rotation: Quat, opacity: f32, sh: &[f32]) {
        assert_eq!(
            sh.len(),
            self.sh_stride(),
            "SH coefficients of another degree"
        );
        self.positions.push(position);
        self.scales.push(scale);
        self.rotations.push(rotation);
        self.opacities.push(opacity);
        self.sh.extend_from_slice(sh);
    }

    /// Appends `other`'s Gaussians, their SH cut or padded with zeros to this degree.
    pub fn extend(&mut self, other: &Gaussians) {
        for i in 0..other.len() {
            let mut sh = vec![0.0; self.sh_stride()];
            let n = sh.len().min(other.sh_stride());
            sh[..n].copy_from_slice(&other.sh_of(i)[..n]);
            self.push(
                other.positions[i],
                other.scales[i],
                other.rotations[i],
                other.opacities[i],
                &sh,
            );
        }
    }
}

/// The SH degree-0 coefficient that gives colour `rgb` (0..1) from any direction.
pub fn dc_of_colour(rgb: [f32; 3]) -> [f32; 3] {
    rgb.map(|c| (c - 0.5) / crate::sh::C0)
}
