//! Real spherical harmonics up to degree 3, in the order and with the
//! signs 3D Gaussian splatting uses: a Gaussian's colour seen from
//! direction `d` is the sum of its coefficients times the basis at `d`,
//! plus 0.5, clamped at 0.

use glam::Vec3;

/// Degree 0.
pub const C0: f32 = 0.282_094_8;
/// Degree 1.
pub const C1: f32 = 0.488_602_5;
/// Degree 2.
pub const C2: [f32; 5] = [
    1.092_548_4,
    -1.092_548_4,
    0.315_391_57,
    -1.092_548_4,
    0.546_274_2,
];
/// Degree 3.
pub const C3: [f32; 7] = [
    -0.590_043_6,
    2.890_611_4,
    -0.457_045_8,
    0.373_176_33,
    -0.457_045_8,
    1.445_305_7,
    -0.590_043_6,
];

/// The basis functions of degree up to `degree` at unit direction `d`,
/// into `out` ((degree + 1)^2 values).
pub fn basis(degree: usize, d: Vec3, out: &mut [f32]) {
    let (x, y, z) = (d.x, d.y, d.z);
    out[0] = C0;
    if degree == 0 {
        return;
    }
    out[1] = -C1 * y;
    out[2] = C1 * z;
    out[3] = -C1 * x;
    if degree == 1 {
        return;
    }
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, yz, xz) = (x * y, y * z, x * z);
    out[4] = C2[0] * xy;
    out[5] = C2[1] * yz;
    out[6] = C2[2] * (2.0 * zz - xx - yy);
    out[7] = C2[3] * xz;
    out[8] = C2[4] * (xx - yy);
    if degree == 2 {
        return;
    }
    out[9] = C3[0] * y * (3.0 * xx - yy);
    out[10] = C3[1] * xy * z;
    out[11] = C3[2] * y * (4.0 * zz - xx - yy);
    out[12] = C3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy);
    out[13] = C3[4] * x * (4.0 * zz - xx - yy);
    out[14] = C3[5] * z * (xx - yy);
    out[15] = C3[6] * x * (xx - 3.0 * yy);
}

/// The colour of coefficients `sh` (coefficient by coefficient, RGB) of
/// degree `degree` seen along unit direction `d`.
pub fn colour(degree: usize, sh: &[f32], d: Vec3) -> [f32; 3] {
    let mut b = [0.0; 16];
    basis(degree, d, &mut b);
    let mut rgb = [0.0f32; 3];
    for (k, weight) in b
        .iter()
        .enumerate()
        .take(crate::gaussians::coefficients(degree))
    {
        for (c, value) in rgb.iter_mut().enumerate() {
            *value += weight * sh[3 * k + c];
        }
    }
    rgb.map(|v| (v + 0.5).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degree_zero_is_the_same_from_every_side() {
        let sh = [0.4, -0.2, 1.0];
        let a = colour(0, &sh, Vec3::X);
        let b = colour(0, &sh, Vec3::new(0.0, -0.6, 0.8));
        assert_eq!(a, b);
        assert!((a[0] - (0.5 + C0 * 0.4)).abs() < 1e-7);
        assert_eq!(
            colour(0, &[-10.0, 0.0, 0.0], Vec3::Z)[0],
            0.0,
            "clamped at 0"
        );
    }

    #[test]
    fn the_basis_is_orthonormal_over_the_sphere() {
        // A Fibonacci sphere: the mean of b_i b_j times 4 pi is the identity.
        let n = 20_000;
        let mut gram = [[0.0f64; 16]; 16];
        let mut b = [0.0; 16];
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let d = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
            basis(3, d, &mut b);
            for (j, row) in gram.iter_mut().enumerate() {
                for (k, cell) in row.iter_mut().enumerate() {
                    *cell += (b[j] * b[k]) as f64;
                }
            }
        }
        let scale = 4.0 * std::f64::consts::PI / n as f64;
        for (j, row) in gram.iter().enumerate() {
            for (k, cell) in row.iter().enumerate() {
                let want = if j == k { 1.0 } else { 0.0 };
                assert!(
                    (cell * scale - want).abs() < 2e-3,
                    "({j}, {k}): {}",
                    cell * scale
                );
            }
        }
    }
}
