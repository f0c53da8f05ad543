//! One tile's pixels blended front to back over its depth-sorted Gaussians,
//! as the reference rasteriser does it: a Gaussian adds to a pixel when its
//! exponent is not positive and its alpha, min(0.99, opacity exp(power)),
//! is at least 1/255; a pixel stops before the Gaussian that would bring
//! its transmittance under 1e-4. What is behind (a mesh's pixel, or the
//! background) is added with the transmittance left. A Gaussian behind
//! the mesh at a pixel is hidden there.
//!
//! Each Gaussian visits the rows of the tile within its reach (where its
//! alpha can reach 1/255), all 16 pixels of a row side by side without
//! branches, so the compiler runs them as SIMD lanes; a row whose pixels
//! have all stopped is passed over. The widest SIMD level the CPU has is
//! chosen at run time (no fused multiply-add, so every level gives the
//! same bits).

use crate::project::{Projected, TILE};

/// Pixels in a tile.
pub const TILE_PIXELS: usize = TILE * TILE;
/// Alpha under this adds nothing.
pub const ALPHA_FLOOR: f32 = 1.0 / 255.0;
/// Alpha is capped at this.
pub const ALPHA_CAP: f32 = 0.99;
/// A pixel whose transmittance would fall under this stops.
pub const TRANSMITTANCE_FLOOR: f32 = 1e-4;
/// The accumulated opacity at which a pixel's depth is read.
const MEDIAN: f32 = 0.5;
/// Gaussians blended between checks that every pixel of the tile is done.
const CHECK_EVERY: usize = 32;

/// What lies behind the Gaussians at each pixel of a tile.
#[derive(Clone, Debug)]
pub struct Behind {
    /// Its colour, RGB per pixel, 0..1.
    pub rgb: [[f32; TILE_PIXELS]; 3],
    /// Its depth per pixel (infinite where it is the background).
    pub depth: [f32; TILE_PIXELS],
}

/// A tile's result.
#[derive(Clone, Debug)]
pub struct TilePixels {
    /// Colour, RGB per pixel.
    pub rgb: [[f32; TILE_PIXELS]; 3],
    /// Depth per pixel: that of the Gaussian at which half the opacity is
    /// reached, else what is behind.
    pub depth: [f32; TILE_PIXELS],
}

/// The SIMD levels the blending runs at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lanes {
    /// The baseline of the target (SSE2 on x86-64, NEON on aarch64).
    Baseline,
    /// AVX2 (x86-64).
    Avx2,
}

impl Lanes {
    /// The widest level this CPU runs.
    pub fn widest() -> Self {
        if Self::Avx2.available() {
            Self::Avx2
        } else {
            Self::Baseline
        }
    }

    /// Whether this CPU runs the level.
    pub fn available(self) -> bool {
        match self {
            Self::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx2 => false,
        }
    }
}

/// Blends `gaussians` (sorted nearest first) over `behind` for the tile
/// whose top-left pixel is `origin`, at SIMD level `lanes`.
///
/// # Panics
/// If the CPU lacks `lanes`.
pub fn blend_tile(
    gaussians: &[&Projected],
    origin: (usize, usize),
    valid: (usize, usize),
    behind: &Behind,
    lanes: Lanes,
) -> TilePixels {
    match lanes {
        Lanes::Baseline => blend(gaussians, origin, valid, behind),
        #[cfg(target_arch = "x86_64")]
        Lanes::Avx2 => {
            assert!(lanes.available(), "this CPU has no AVX2");
            // SAFETY: the CPU was checked to have AVX2.
            unsafe { blend_avx2(gaussians, origin, valid, behind) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Lanes::Avx2 => panic!("AVX2 is an x86-64 level"),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blend_avx2(
    gaussians: &[&Projected],
    origin: (usize, usize),
    valid: (usize, usize),
    behind: &Behind,
) -> TilePixels {
    blend(gaussians, origin, valid, behind)
}

/// e^x for x in [-87, 0] (less is taken as -87), within about 2e-7 of it:
/// 2^n times a degree-6 polynomial of the remainder, in plain arithmetic
/// so that it runs in SIMD lanes.
#[inline(always)]
pub fn exp_non_positive(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    const LN2_HIGH: f32 = 0.693_145_75;
    const LN2_LOW: f32 = 1.428_606_8e-6;
    // 1.5 x 2^23: adding it rounds to a whole number held in the low bits.
    const ROUNDER: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 0.0);
    let shifted = x * LOG2_E + ROUNDER;
    let n = shifted - ROUNDER;
    let r = x - n * LN2_HIGH - n * LN2_LOW;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let whole = shifted.to_bits() as i32 - ROUNDER.to_bits() as i32;
    f32::from_bits(((whole + 127) << 23) as u32) * p
}

/// Row `j` of a tile's values.
#[inline(always)]
fn row_of(values: &mut [f32; TILE_PIXELS], j: usize) -> &mut [f32; TILE] {
    (&mut values[j * TILE..(j + 1) * TILE])
        .try_into()
        .expect("a row of a tile")
}

#[inline(always)]
fn blend(
    gaussians: &[&Projected],
    origin: (usize, usize),
    valid: (usize, usize),
    behind: &Behind,
) -> TilePixels {
    // The columns' x, the same in every row; pixels outside the image start done.
    let columns: [f32; TILE] = std::array::from_fn(|i| (origin.0 + i) as f32);
    let mut done: [f32; TILE_PIXELS] = std::array::from_fn(|k| {
        let outside = k % TILE >= valid.0 || k / TILE >= valid.1;
        if outside { 1.0 } else { 0.0 }
    });
    let mut transmittance = [1.0f32; TILE_PIXELS];
    let mut rgb = [[0.0f32; TILE_PIXELS]; 3];
    let mut median = [f32::INFINITY; TILE_PIXELS];
    let mut found = [0.0f32; TILE_PIXELS];
    for (n, g) in gaussians.iter().enumerate() {
        if n % CHECK_EVERY == 0 && done.iter().all(|&d| d != 0.0) {
            break;
        }
        let [a, b, c] = g.conic;
        let [red, green, blue] = g.colour;
        // Only the rows of the tile its alpha can reach.
        let above = g.centre.y - origin.1 as f32;
        let j0 = (above - g.reach).ceil().clamp(0.0, TILE as f32) as usize;
        let j1 = ((above + g.reach).floor() + 1.0).clamp(0.0, TILE as f32) as usize;
        let [reds, greens, blues] = &mut rgb;
        for j in j0..j1 {
            // A whole row of 16 at a time: a fixed length the compiler
            // runs in SIMD lanes with no remainder; the pixels out of the
            // Gaussian's reach fail the alpha floor as in the reference.
            let dy = g.centre.y - (origin.1 + j) as f32;
            let behind_depth: &[f32; TILE] = behind.depth[j * TILE..(j + 1) * TILE]
                .try_into()
                .expect("a row of a tile");
            let done = row_of(&mut done, j);
            if done.iter().all(|&d| d != 0.0) {
                continue;
            }
            let transmittance = row_of(&mut transmittance, j);
            let median = row_of(&mut median, j);
            let found = row_of(&mut found, j);
            let reds = row_of(reds, j);
            let greens = row_of(greens, j);
            let blues = row_of(blues, j);
            for x in 0..TILE {
                let dx = g.centre.x - columns[x];
                let power = -0.5 * (a * dx * dx + c * dy * dy) - b * dx * dy;
                let alpha = (g.opacity * exp_non_positive(power)).min(ALPHA_CAP);
                let t = transmittance[x];
                let next = t * (1.0 - alpha);
                let live = (done[x] == 0.0)
                    & (power <= 0.0)
                    & (alpha >= ALPHA_FLOOR)
                    & (g.depth < behind_depth[x]);
                let stop = live & (next < TRANSMITTANCE_FLOOR);
                let add = live & !stop;
                let weight = if add { alpha * t } else { 0.0 };
                reds[x] += red * weight;
                greens[x] += green * weight;
                blues[x] += blue * weight;
                let reaches = add & (found[x] == 0.0) & (next <= MEDIAN);
                median[x] = if reaches { g.depth } else { median[x] };
                found[x] = if reaches { 1.0 } else { found[x] };
                transmittance[x] = if add { next } else { t };
                done[x] = if stop { 1.0 } else { done[x] };
            }
        }
    }
    for k in 0..TILE_PIXELS {
        let t = transmittance[k];
        for (channel, behind) in rgb.iter_mut().zip(&behind.rgb) {
            channel[k] += t * behind[k];
        }
        if found[k] == 0.0 {
            median[k] = behind.depth[k];
        }
    }
    TilePixels { rgb, depth: median }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exponential_is_within_its_bound() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -87.0 * i as f32 / 200_000.0;
            let want = (x as f64).exp();
            let got = exp_non_positive(x) as f64;
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 3e-7, "relative error {worst}");
        assert_eq!(exp_non_positive(0.0), 1.0);
        assert!(exp_non_positive(-1000.0) < 1e-37);
    }
}
