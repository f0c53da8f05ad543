//! The rasteriser: flat-shaded triangles and sphere-shaded splats into a
//! colour and depth buffer. Rows are cut into bands drawn in parallel; each
//! band draws every primitive in the same order with a strict depth test,
//! so the image does not depend on the thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::view::View;

/// Rows per parallel band.
const BAND_ROWS: usize = 16;
/// Nearest depth drawn (metres); triangles are clipped to it.
pub const NEAR: f32 = 0.01;
/// Light not from the sun.
const AMBIENT: f32 = 0.35;

/// A world-space triangle of one colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Corners, counter-clockwise seen from the front.
    pub corners: [Vec3; 3],
    /// Linear RGB in [0, 1].
    pub colour: [f32; 3],
}

/// A world-space particle drawn as a shaded sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Splat {
    /// Centre.
    pub centre: Vec3,
    /// Radius (metres).
    pub radius: f32,
    /// Linear RGB in [0, 1].
    pub colour: [f32; 3],
}

/// A rendered image: RGB bytes, row-major from the top, and depth in metres
/// (infinite where nothing was drawn).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// `height x width x 3` bytes.
    pub rgb: Vec<u8>,
    /// `height x width` depths along the optical axis, when asked for.
    pub depth: Option<Vec<f32>>,
}

/// What to draw and how it is lit.
pub struct Frame<'a> {
    /// Triangles.
    pub triangles: &'a [Triangle],
    /// Splats.
    pub splats: &'a [Splat],
    /// Direction the light travels, in the world.
    pub light: Vec3,
    /// Colour where nothing is drawn.
    pub background: [f32; 3],
}

/// A triangle in pixels with its camera-space normal's shade.
struct ScreenTriangle {
    p: [(f32, f32); 3],
    inv_z: [f32; 3],
    rgb: [u8; 3],
    rows: (usize, usize),
}

/// A splat in pixels.
struct ScreenSplat {
    u: f32,
    v: f32,
    z: f32,
    radius_px: f32,
    radius: f32,
    colour: [f32; 3],
    rows: (usize, usize),
}

fn to_byte(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// `colour` lit by a sun at cosine `lambert` to the surface's normal, with ambient light.
pub fn shade(colour: [f32; 3], lambert: f32) -> [f32; 3] {
    let k = AMBIENT + (1.0 - AMBIENT) * lambert.max(0.0);
    colour.map(|c| c * k)
}

/// The camera-space polygon of `t` clipped to `z >= NEAR` (0, 3 or 4 corners).
fn clip_near(c: [Vec3; 3]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(4);
    for k in 0..3 {
        let (a, b) = (c[k], c[(k + 1) % 3]);
        if a.z >= NEAR {
            out.push(a);
        }
        if (a.z >= NEAR) != (b.z >= NEAR) {
            let s = (NEAR - a.z) / (b.z - a.z);
            out.push(a + (b - a) * s);
        }
    }
    out
}

fn row_span(view: &View, v_min: f32, v_max: f32) -> Option<(usize, usize)> {
    let top = v_min.floor().max(0.0);
    let bottom = (v_max.ceil() + 1.0).min(view.height as f32);
    (bottom > top).then_some((top as usize, bottom as usize))
}

fn screen_triangles(view: &View, frame: &Frame) -> Vec<ScreenTriangle> {
    let eye = view.eye();
    let light = -frame.light.normalize();
    let mut out = Vec::new();
    for t in frame.triangles {
        let [a, b, c] = t.corners;
        let normal = (b - a).cross(c - a);
        // Faces seen from behind are culled: every solid drawn is closed.
        if normal.dot(a - eye) >= 0.0 {
            continue;
        }
        let rgb = shade(t.colour, normal.normalize().dot(light)).map(to_byte);
        let camera = t.corners.map(|p| view.world_to_camera.transform_point3(p));
        let polygon = clip_near(camera);
        for k in 1..polygon.len().saturating_sub(1) {
            let corners = [polygon[0], polygon[k], polygon[k + 1]];
            let projected = corners.map(|p| view.project(p));
            let p = projected.map(|(u, v, _)| (u, v));
            let (v_min, v_max) = p.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(_, v)| {
                (lo.min(v), hi.max(v))
            });
            if let Some(rows) = row_span(view, v_min, v_max) {
                out.push(ScreenTriangle {
                    p,
                    inv_z: projected.map(|(_, _, z)| 1.0 / z),
                    rgb,
                    rows,
                });
            }
        }
    }
    out
}

fn screen_splats(view: &View, splats: &[Splat]) -> Vec<ScreenSplat> {
    splats
        .par_iter()
        .filter_map(|s| {
            let p = view.world_to_camera.transform_point3(s.centre);
            if p.z - s.radius < NEAR {
                return None;
            }
            let (u, v, z) = view.project(p);
            let radius_px = (view.fx * s.radius / z).max(0.5);
            let rows = row_span(view, v - radius_px, v + radius_px)?;
            (u + radius_px >= 0.0 && u - radius_px < view.width as f32).then_some(ScreenSplat {
                u,
                v,
                z,
                radius_px,
                radius: s.radius,
                colour: s.colour,
                rows,
            })
        })
        .collect()
}

fn edge(a: (f32, f32), b: (f32, f32), p: (f32, f32)) -> f32 {
    (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
}

/// Draws `t` into the band of rows starting at `top`.
fn draw_triangle(t: &ScreenTriangle, width: usize, top: usize, rgb: &mut [u8], depth: &mut [f32]) {
    let rows = rgb.len() / (3 * width);
    let (r0, r1) = (t.rows.0.max(top), t.rows.1.min(top + rows));
    let area = edge(t.p[0], t.p[1], t.p[2]);
    if r0 >= r1 || area.abs() < 1e-12 {
        return;
    }
    let (u_min, u_max) = t.p.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(u, _)| {
        (lo.min(u), hi.max(u))
    });
    let c0 = u_min.floor().max(0.0) as usize;
    let c1 = ((u_max.ceil() + 1.0).min(width as f32)).max(0.0) as usize;
    for row in r0..r1 {
        let y = row as f32;
        for col in c0..c1 {
            let p = (col as f32, y);
            let w0 = edge(t.p[1], t.p[2], p) / area;
            let w1 = edge(t.p[2], t.p[0], p) / area;
            let w2 = 1.0 - w0 - w1;
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let z = 1.0 / (w0 * t.inv_z[0] + w1 * t.inv_z[1] + w2 * t.inv_z[2]);
            let i = (row - top) * width + col;
            if z < depth[i] {
                depth[i] = z;
                rgb[3 * i..3 * i + 3].copy_from_slice(&t.rgb);
            }
        }
    }
}

/// Draws `s` into the band of rows starting at `top`, lit by `light` (camera frame).
fn draw_splat(
    s: &ScreenSplat,
    width: usize,
    top: usize,
    light: Vec3,
    rgb: &mut [u8],
    depth: &mut [f32],
) {
    let rows = rgb.len() / (3 * width);
    let (r0, r1) = (s.rows.0.max(top), s.rows.1.min(top + rows));
    let c0 = (s.u - s.radius_px).floor().max(0.0) as usize;
    let c1 = ((s.u + s.radius_px).ceil() + 1.0).clamp(0.0, width as f32) as usize;
    let inv_r = 1.0 / s.radius_px;
    for row in r0..r1 {
        let dv = (row as f32 - s.v) * inv_r;
        for col in c0..c1 {
            let du = (col as f32 - s.u) * inv_r;
            let d2 = du * du + dv * dv;
            if d2 > 1.0 {
                continue;
            }
            let h = (1.0 - d2).sqrt();
            let z = s.z - s.radius * h;
            let i = (row - top) * width + col;
            if z < depth[i] {
                depth[i] = z;
                let normal = Vec3::new(du, dv, -h);
                let colour = shade(s.colour, normal.dot(light));
                rgb[3 * i..3 * i + 3].copy_from_slice(&colour.map(to_byte));
            }
        }
    }
}

/// Renders `frame` as seen by `view`; the depth buffer is kept when `with_depth`.
pub fn rasterise(view: &View, frame: &Frame, with_depth: bool) -> Image {
    let (width, height) = (view.width, view.height);
    let mut rgb = vec![0u8; width * height * 3];
    let mut depth = vec![f32::INFINITY; width * height];
    rasterise_into(view, frame, &mut rgb, &mut depth);
    Image {
        width,
        height,
        rgb,
        depth: with_depth.then_some(depth),
    }
}

/// Renders `frame` as seen by `view` into `rgb` (width x height x 3) and
/// `depth` (width x height), overwriting every pixel of both.
///
/// # Panics
/// If a buffer's length does not match the view.
pub fn rasterise_into(view: &View, frame: &Frame, rgb: &mut [u8], depth: &mut [f32]) {
    let width = view.width;
    assert_eq!(rgb.len(), width * view.height * 3, "rgb buffer size");
    assert_eq!(depth.len(), width * view.height, "depth buffer size");
    let triangles = screen_triangles(view, frame);
    let splats = screen_splats(view, frame.splats);
    let light = view
        .world_to_camera
        .transform_vector3(-frame.light.normalize());
    let background = frame.background.map(to_byte);
    rgb.par_chunks_mut(BAND_ROWS * width * 3)
        .zip(depth.par_chunks_mut(BAND_ROWS * width))
        .enumerate()
        .for_each(|(band, (rgb, depth))| {
            let top = band * BAND_ROWS;
            for px in rgb.chunks_exact_mut(3) {
                px.copy_from_slice(&background);
            }
            depth.fill(f32::INFINITY);
            for t in &triangles {
                if t.rows.0 < top + BAND_ROWS && t.rows.1 > top {
                    draw_triangle(t, width, top, rgb, depth);
                }
            }
            for s in &splats {
                if s.rows.0 < top + BAND_ROWS && s.rows.1 > top {
                    draw_splat(s, width, top, light, rgb, depth);
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Affine3A;

    fn view() -> View {
        View {
            width: 64,
            height: 48,
            fx: 50.0,
            fy: 50.0,
            cx: 31.5,
            cy: 23.5,
            world_to_camera: Affine3A::IDENTITY,
        }
    }

    #[test]
    fn a_nearer_splat_hides_a_farther_one_and_depth_is_its_front() {
        let splats = [
            Splat {
                centre: Vec3::new(0.0, 0.0, 2.0),
                radius: 0.2,
                colour: [0.0, 0.0, 1.0],
            },
            Splat {
                centre: Vec3::new(0.0, 0.0, 1.0),
                radius: 0.1,
                colour: [1.0, 0.0, 0.0],
            },
        ];
        let frame = Frame {
            triangles: &[],
            splats: &splats,
            light: Vec3::Z,
            background: [0.0; 3],
        };
        let image = rasterise(&view(), &frame, true);
        let centre = 24 * 64 + 32;
        assert!(image.rgb[3 * centre] > 100 && image.rgb[3 * centre + 2] == 0);
        let depth = image.depth.expect("asked for")[centre];
        assert!((depth - 0.9).abs() < 0.01, "{depth}");
        assert_eq!(&image.rgb[0..3], &[0, 0, 0]);
    }

    #[test]
    fn a_triangle_behind_the_camera_is_clipped_and_back_faces_are_culled() {
        let front = Triangle {
            corners: [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(-1.0, 1.0, 1.0),
                Vec3::new(1.0, 0.0, -0.5),
            ],
            colour: [1.0; 3],
        };
        let back = Triangle {
            corners: [front.corners[0], front.corners[2], front.corners[1]],
            colour: [1.0; 3],
        };
        let draw = |t: Triangle| {
            let triangles = [t];
            let frame = Frame {
                triangles: &triangles,
                splats: &[],
                light: -Vec3::Z,
                background: [0.0; 3],
            };
            rasterise(&view(), &frame, false)
                .rgb
                .iter()
                .filter(|&&c| c > 0)
                .count()
        };
        assert!(draw(front) > 100);
        assert_eq!(draw(back), 0);
    }
}
