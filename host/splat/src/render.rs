//! A frame of Gaussians, stage by stage: every Gaussian projected, each
//! listed in the 16 x 16 tiles its 3-sigma square touches, each tile's
//! list sorted nearest first (ties in index order), and every tile
//! blended. Threads take whole Gaussians and whole tiles and the results
//! are put together in a fixed order, so any thread count gives the same
//! bytes.

use rayon::prelude::*;
use std::time::{Duration, Instant};

use crate::blend::{Behind, Lanes, TILE_PIXELS, blend_tile};
use crate::camera::Camera;
use crate::gaussians::Gaussians;
use crate::project::{NEAR, Projected, Projector, TILE, tile_grid};

/// What the Gaussians are drawn over: one colour, or a rasterised layer
/// (a mesh's colour and depth per pixel) that hides what is behind it.
#[derive(Clone, Copy, Debug)]
pub enum Backdrop<'a> {
    /// One colour, RGB 0..1, at infinite depth.
    Colour([f32; 3]),
    /// Per pixel, row by row: RGB bytes (3 per pixel) and depth in metres
    /// along the view axis (infinite where nothing is drawn).
    Layer {
        /// RGB bytes.
        rgb: &'a [u8],
        /// Depth, metres.
        depth: &'a [f32],
    },
}

/// A rendered image.
#[derive(Clone, Debug, PartialEq)]
pub struct SplatImage {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// RGB, 0 or more (1 is full), 3 per pixel, row by row.
    pub rgb: Vec<f32>,
    /// Depth per pixel, metres along the view axis: that of the Gaussian
    /// at which the pixel's accumulated opacity reaches one half, else the
    /// backdrop's (infinite for a colour).
    pub depth: Vec<f32>,
}

impl SplatImage {
    /// The colours as bytes, each channel clamped to 0..1 and rounded.
    pub fn rgb8(&self) -> Vec<u8> {
        self.rgb
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect()
    }
}

/// Wall time of each stage of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Projecting every Gaussian.
    pub projection: Duration,
    /// Listing them in the tiles they touch.
    pub binning: Duration,
    /// Sorting each tile's list.
    pub sorting: Duration,
    /// Blending every tile.
    pub blending: Duration,
}

impl std::ops::AddAssign for StageTimes {
    fn add_assign(&mut self, other: Self) {
        self.projection += other.projection;
        self.binning += other.binning;
        self.sorting += other.sorting;
        self.blending += other.blending;
    }
}

/// How to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// The SIMD level of the blending.
    pub lanes: Lanes,
    /// Gaussians nearer than this are culled (metres along the view axis).
    pub near: f32,
}

impl Default for RenderSettings {
    /// The widest SIMD level, and the reference's near plane.
    fn default() -> Self {
        Self {
            lanes: Lanes::widest(),
            near: NEAR,
        }
    }
}

/// Why a backdrop does not fit the image.
#[derive(Debug, thiserror::Error)]
#[error("the backdrop holds {found} values where a {width}x{height} image needs {expected}")]
pub struct BackdropSizeError {
    /// Values given.
    pub found: usize,
    /// Values needed.
    pub expected: usize,
    /// The image's width.
    pub width: usize,
    /// The image's height.
    pub height: usize,
}

/// Renders the sets of Gaussians in `sets` together (as one set, in
/// their order) as `camera` sees them over `backdrop`.
pub fn render(
    sets: &[&Gaussians],
    camera: &Camera,
    backdrop: Backdrop,
    settings: RenderSettings,
) -> Result<SplatImage, BackdropSizeError> {
    render_timed(sets, camera, backdrop, settings).map(|(image, _)| image)
}

/// [`render`], with the wall time of each stage.
pub fn render_timed(
    sets: &[&Gaussians],
    camera: &Camera,
    backdrop: Backdrop,
    settings: RenderSettings,
) -> Result<(SplatImage, StageTimes), BackdropSizeError> {
    let (width, height) = (camera.width, camera.height);
    check_backdrop(backdrop, width, height)?;
    let mut times = StageTimes::default();
    let started = Instant::now();
    let projector = Projector::new(camera, settings.near);
    let mut projected: Vec<Projected> = Vec::new();
    for gaussians in sets {
        projected.par_extend(
            (0..gaussians.len())
                .into_par_iter()
                .filter_map(|i| projector.project(gaussians, i)),
        );
    }
    times.projection = started.elapsed();

    let started = Instant::now();
    let grid = tile_grid(width, height);
    let mut lists: Vec<Vec<&Projected>> = vec![Vec::new(); grid.0 * grid.1];
    for p in &projected {
        let [x0, x1, y0, y1] = p.tiles;
        for ty in y0..y1 {
            for tx in x0..x1 {
                lists[ty as usize * grid.0 + tx as usize].push(p);
            }
        }
    }
    times.binning = started.elapsed();

    let started = Instant::now();
    // Stable: equal depths keep their index order.
    lists
        .par_iter_mut()
        .for_each(|list| list.sort_by(|a, b| a.depth.total_cmp(&b.depth)));
    times.sorting = started.elapsed();

    let started = Instant::now();
    let tiles: Vec<_> = lists
        .par_iter()
        .enumerate()
        .map(|(t, list)| {
            let (origin, valid) = tile_place(t, grid, width, height);
            let behind = behind_of(backdrop, width, origin, valid);
            blend_tile(list, origin, valid, &behind, settings.lanes)
        })
        .collect();
    let mut image = SplatImage {
        width,
        height,
        rgb: vec![0.0; 3 * width * height],
        depth: vec![f32::INFINITY; width * height],
    };
    for (t, tile) in tiles.iter().enumerate() {
        let (origin, valid) = tile_place(t, grid, width, height);
        for j in 0..valid.1 {
            for i in 0..valid.0 {
                let (k, at) = (j * TILE + i, (origin.1 + j) * width + origin.0 + i);
                for c in 0..3 {
                    image.rgb[3 * at + c] = tile.rgb[c][k];
                }
                image.depth[at] = tile.depth[k];
            }
        }
    }
    times.blending = started.elapsed();
    Ok((image, times))
}

/// Tile `t` of `grid` in an image of `width` x `height`: its top-left
/// pixel, and how many of its pixels across and down are in the image.
fn tile_place(
    t: usize,
    grid: (usize, usize),
    width: usize,
    height: usize,
) -> ((usize, usize), (usize, usize)) {
    let origin = ((t % grid.0) * TILE, (t / grid.0) * TILE);
    (
        origin,
        ((width - origin.0).min(TILE), (height - origin.1).min(TILE)),
    )
}

fn check_backdrop(
    backdrop: Backdrop,
    width: usize,
    height: usize,
) -> Result<(), BackdropSizeError> {
    if let Backdrop::Layer { rgb, depth } = backdrop {
        let pixels = width * height;
        for (found, expected) in [(rgb.len(), 3 * pixels), (depth.len(), pixels)] {
            if found != expected {
                return Err(BackdropSizeError {
                    found,
                    expected,
                    width,
                    height,
                });
            }
        }
    }
    Ok(())
}

/// The backdrop's pixels of the tile at `origin` (`valid` of them across and down).
fn behind_of(
    backdrop: Backdrop,
    width: usize,
    origin: (usize, usize),
    valid: (usize, usize),
) -> Behind {
    let mut behind = Behind {
        rgb: [[0.0; TILE_PIXELS]; 3],
        depth: [f32::INFINITY; TILE_PIXELS],
    };
    match backdrop {
        Backdrop::Colour(colour) => {
            for (channel, value) in behind.rgb.iter_mut().zip(colour) {
                channel.fill(value);
            }
        }
        Backdrop::Layer { rgb, depth } => {
            for j in 0..valid.1 {
                for i in 0..valid.0 {
                    let (k, at) = (j * TILE + i, (origin.1 + j) * width + origin.0 + i);
                    for c in 0..3 {
                        behind.rgb[c][k] = rgb[3 * at + c] as f32 / 255.0;
                    }
                    behind.depth[k] = depth[at];
                }
            }
        }
    }
    behind
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussians::dc_of_colour;
    use glam::{Quat, Vec3};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    fn camera() -> Camera {
        Camera::looking_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 200.0, 72, 40)
    }

    /// `n` random Gaussians of SH degree 3 about the origin, some behind the camera.
    fn scene(n: usize, seed: u64) -> Gaussians {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut g = Gaussians::new(3);
        for _ in 0..n {
            let position = Vec3::new(
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.4..0.4),
                rng.random_range(-1.0..2.5),
            );
            let scale = Vec3::new(
                rng.random_range(0.002..0.05),
                rng.random_range(0.002..0.05),
                rng.random_range(0.002..0.05),
            );
            let rotation = Quat::from_euler(
                glam::EulerRot::XYZ,
                rng.random_range(0.0..6.3),
                rng.random_range(0.0..6.3),
                rng.random_range(0.0..6.3),
            );
            let sh: Vec<f32> = (0..48).map(|_| rng.random_range(-0.5..0.5)).collect();
            g.push(position, scale, rotation, rng.random_range(0.05..1.0), &sh);
        }
        g
    }

    fn draw(g: &Gaussians, backdrop: Backdrop, lanes: Lanes) -> SplatImage {
        render(
            &[g],
            &camera(),
            backdrop,
            RenderSettings {
                lanes,
                ..RenderSettings::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn one_gaussian_at_its_centre_is_its_opacity_over_the_background() {
        let mut g = Gaussians::new(0);
        let colour = [0.9, 0.2, 0.4];
        // Its centre on pixel (36, 20): the principal point is (35.5, 19.5).
        let at = Vec3::new(0.5 * 2.0 / 200.0, -0.5 * 2.0 / 200.0, 0.0);
        g.push(
            at,
            Vec3::splat(0.01),
            Quat::IDENTITY,
            0.6,
            &dc_of_colour(colour),
        );
        let background = [0.1, 0.1, 0.1];
        let image = draw(&g, Backdrop::Colour(background), Lanes::Baseline);
        let k = 20 * 72 + 36;
        for c in 0..3 {
            let want = 0.6 * colour[c] + 0.4 * background[c];
            assert!((image.rgb[3 * k + c] - want).abs() < 1e-5, "channel {c}");
        }
        assert_eq!(image.depth[k], 2.0, "opacity 0.6 passes one half");
        assert_eq!(image.depth[0], f32::INFINITY);
        assert_eq!(&image.rgb[0..3], &background);
    }

    #[test]
    fn any_thread_count_and_simd_level_give_the_same_bytes() {
        let g = scene(3000, 7);
        let base = draw(&g, Backdrop::Colour([0.0; 3]), Lanes::Baseline);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let again = pool.install(|| draw(&g, Backdrop::Colour([0.0; 3]), Lanes::Baseline));
            assert_eq!(again, base, "{threads} threads");
        }
        if Lanes::Avx2.available() {
            assert_eq!(
                draw(&g, Backdrop::Colour([0.0; 3]), Lanes::Avx2),
                base,
                "AVX2"
            );
        }
    }

    #[test]
    fn a_mesh_layer_hides_the_gaussians_behind_it_and_shows_those_in_front() {
        let mut g = Gaussians::new(0);
        let red = dc_of_colour([1.0, 0.0, 0.0]);
        g.push(Vec3::ZERO, Vec3::splat(0.05), Quat::IDENTITY, 0.99, &red);
        let pixels = 72 * 40;
        let grey = vec![128u8; 3 * pixels];
        let k = 20 * 72 + 36;
        // A wall 1.5 m away hides the Gaussian 2 m away.
        let near = vec![1.5f32; pixels];
        let hidden = draw(
            &g,
            Backdrop::Layer {
                rgb: &grey,
                depth: &near,
            },
            Lanes::Baseline,
        );
        assert_eq!(hidden.rgb8()[3 * k..3 * k + 3], [128, 128, 128]);
        assert_eq!(hidden.depth[k], 1.5);
        // A wall 3 m away is hidden by it.
        let far = vec![3.0f32; pixels];
        let shown = draw(
            &g,
            Backdrop::Layer {
                rgb: &grey,
                depth: &far,
            },
            Lanes::Baseline,
        );
        let rgb = &shown.rgb8()[3 * k..3 * k + 3];
        assert!(rgb[0] > 240 && rgb[1] < 10, "{rgb:?}");
        assert_eq!(shown.depth[k], 2.0);
        let short = vec![0u8; 5];
        let refused = render(
            &[&g],
            &camera(),
            Backdrop::Layer {
                rgb: &short,
                depth: &far,
            },
            RenderSettings::default(),
        );
        assert!(refused.unwrap_err().to_string().contains("holds 5 values"));
    }
}
