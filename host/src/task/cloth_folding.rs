//! Cloth folding success (pipeline.md): the particles seen from above are
//! rasterised, cleaned by morphology, reduced to their largest connected
//! piece; its contour simplified must have 3 or 4 corners, and the minimal
//! enclosing triangle must fit it (IoU and area ratio over thresholds).
//! The contour and its corners are the ones OpenCV's `findContours` and
//! `approxPolyDP` give, which the released code calls (compared once with
//! OpenCV 5.1 on 399 random masks: the same points in the same order;
//! benches/README.md, "The cloth's corners").
//!
//! As measured in the released code's pitfall, the enclosing triangle often
//! reaches past the raster: our rule compares it on a canvas that holds the
//! whole triangle, and takes its area from its vertices. The released rule
//! ([`ClothRule::Released`]) draws it on the raster, clipped, as the
//! released code does (its raster origin at the particles' minimum less 8 %
//! of their span on each axis, scale (side - 1) / span, particles and
//! triangle on whole pixels, the triangle filled as OpenCV's
//! `fillConvexPoly` fills it), so a flat square sheet passes it.

use glam::{Vec2, Vec3};

use super::convex_fill::fill_convex_polygon;
use crate::sim::hull::convex_hull;
use serde::{Deserialize, Serialize};

/// One way of judging a cloth episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClothRule {
    /// The triangle compared whole, on a canvas that holds it.
    #[default]
    Ours,
    /// The released code's: the triangle drawn on the raster, clipped.
    Released,
}

impl ClothRule {
    /// Every cloth rule.
    pub const ALL: [ClothRule; 2] = [ClothRule::Ours, ClothRule::Released];

    /// The rule's name in task files and results.
    pub fn name(self) -> &'static str {
        match self {
            ClothRule::Ours => "ours",
            ClothRule::Released => "released",
        }
    }
}

/// The cloth criterion's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClothFolding {
    /// The rule that decides an episode's success (both are recorded).
    #[serde(default)]
    pub rule: ClothRule,
    /// Raster side (pixels).
    pub resolution: usize,
    /// Padding around the particles, as a fraction of their extent, on each side.
    pub padding: f32,
    /// Radius of the dot drawn per particle (pixels).
    pub dot_radius: f32,
    /// Side of the square closing kernel (pixels).
    pub close: usize,
    /// Side of the square opening kernel (pixels).
    pub open: usize,
    /// Douglas-Peucker tolerance as a fraction of the contour's length.
    pub simplify: f32,
    /// Least IoU of the mask with its enclosing triangle.
    pub min_iou: f32,
    /// Least ratio of the mask's area to the triangle's.
    pub min_area_ratio: f32,
}

impl Default for ClothFolding {
    fn default() -> Self {
        Self {
            rule: ClothRule::Ours,
            resolution: 256,
            padding: 0.08,
            dot_radius: 2.0,
            close: 5,
            open: 3,
            simplify: 0.03,
            min_iou: 0.72,
            min_area_ratio: 0.80,
        }
    }
}

/// What the cloth criterion measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClothFoldingResult {
    /// Corners of the simplified contour.
    pub corners: usize,
    /// IoU of the mask and its minimal enclosing triangle.
    pub iou: f32,
    /// Mask area over triangle area.
    pub area_ratio: f32,
    /// The IoU needed.
    pub min_iou: f32,
    /// The area ratio needed.
    pub min_area_ratio: f32,
    /// Whether the fold succeeded.
    pub success: bool,
}

/// A binary image, row-major.
#[derive(Clone, Debug, PartialEq)]
struct Mask {
    side: usize,
    on: Vec<bool>,
}

impl Mask {
    fn get(&self, x: isize, y: isize) -> Option<bool> {
        let s = self.side as isize;
        (x >= 0 && y >= 0 && x < s && y < s).then(|| self.on[y as usize * self.side + x as usize])
    }

    /// Square max (dilate) or min (erode) filter of side `k`; outside the
    /// image counts as `outside`.
    fn filter(&self, k: usize, dilate: bool, outside: bool) -> Self {
        let r = (k / 2) as isize;
        let pass = |src: &Mask, horizontal: bool| {
            let mut out = src.clone();
            for y in 0..src.side as isize {
                for x in 0..src.side as isize {
                    let mut acc = !dilate;
                    for o in -r..=r {
                        let v = if horizontal {
                            src.get(x + o, y)
                        } else {
                            src.get(x, y + o)
                        }
                        .unwrap_or(outside);
                        acc = if dilate { acc || v } else { acc && v };
                    }
                    out.on[y as usize * src.side + x as usize] = acc;
                }
            }
            out
        };
        pass(&pass(self, true), false)
    }

    /// The largest 8-connected piece, and its pixel count.
    fn largest_component(&self) -> (Self, usize) {
        let mut label = vec![0u32; self.on.len()];
        let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
        for start in 0..self.on.len() {
            if !self.on[start] || label[start] != 0 {
                continue;
            }
            next += 1;
            let (mut stack, mut size) = (vec![start], 0usize);
            label[start] = next;
            while let Some(p) = stack.pop() {
                size += 1;
                let (x, y) = ((p % self.side) as isize, (p / self.side) as isize);
                for (dx, dy) in NEIGHBOURS {
                    if self.get(x + dx, y + dy) == Some(true) {
                        let q = (y + dy) as usize * self.side + (x + dx) as usize;
                        if label[q] == 0 {
                            label[q] = next;
                            stack.push(q);
                        }
                    }
                }
            }
            if size > best_size {
                (best, best_size) = (next, size);
            }
        }
        (
            Self {
                side: self.side,
                on: label.iter().map(|&l| l == best && l != 0).collect(),
            },
            best_size,
        )
    }

    /// The outer boundary of the (single) piece, by Moore-neighbour tracing,
    /// as pixel centres, in OpenCV's order.
    fn contour(&self) -> Vec<Vec2> {
        let Some(start) = self.on.iter().position(|&v| v) else {
            return Vec::new();
        };
        let start = ((start % self.side) as isize, (start / self.side) as isize);
        let mut contour = vec![start];
        let (mut current, mut from) = (start, 4usize); // entered from the west
        loop {
            let mut found = None;
            for turn in 1..=8 {
                let dir = (from + turn) % 8;
                let (dx, dy) = NEIGHBOURS[dir];
                if self.get(current.0 + dx, current.1 + dy) == Some(true) {
                    found = Some((dir, (current.0 + dx, current.1 + dy)));
                    break;
                }
            }
            let Some((dir, next)) = found else { break };
            // Search the next neighbourhood starting just past where we came from.
            from = (dir + 4) % 8;
            if next == start && contour.len() > 1 {
                break;
            }
            contour.push(next);
            current = next;
            if contour.len() > 4 * self.on.len() {
                break;
            }
        }
        // OpenCV's `findContours` goes the other way round from the same
        // first pixel (down the left side first).
        contour[1..].reverse();
        contour
            .into_iter()
            .map(|(x, y)| Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
            .collect()
    }
}

/// The eight neighbours, clockwise from east (image y down).
const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// The corners of the closed `contour` simplified by Douglas-Peucker with
/// tolerance `epsilon`, step for step as OpenCV's `approxPolyDP` (closed)
/// takes them, which the released rule calls: the first split at two
/// nearly farthest points (three rounds of "the point farthest from the
/// last"), the tolerance to each piece's line, the first farthest point
/// where several tie, and a last pass that drops each corner within
/// `epsilon / sqrt(2)` of the line through its neighbours when that line
/// is not axis-aligned and the corner lies between them.
fn simplify_closed(contour: &[Vec2], epsilon: f32) -> Vec<Vec2> {
    let n = contour.len();
    if n == 0 {
        return Vec::new();
    }
    let point = |k: usize| contour[k % n].as_dvec2();
    let tolerance = f64::from(epsilon).powi(2);
    let (mut first, mut offset, mut farthest) = (0, 0, 0.0);
    for _ in 0..3 {
        first = (first + offset) % n;
        farthest = 0.0;
        for j in 1..n {
            let d = point(first + j).distance_squared(point(first));
            if d > farthest {
                (farthest, offset) = (d, j);
            }
        }
    }
    if farthest <= tolerance {
        return vec![contour[first]];
    }
    let second = (first + offset) % n;
    let mut corners = Vec::new();
    // Pieces of the contour, from a corner forwards to the next; the one on
    // top is the next along the contour.
    let mut pieces = vec![(second, first), (first, second)];
    while let Some((a, b)) = pieces.pop() {
        let (pa, d) = (point(a), point(b) - point(a));
        let (mut widest, mut at) = (0.0, None);
        let mut k = (a + 1) % n;
        while k != b {
            let q = point(k) - pa;
            let off_line = (q.y * d.x - q.x * d.y).abs();
            if off_line > widest {
                (widest, at) = (off_line, Some(k));
            }
            k = (k + 1) % n;
        }
        match at {
            Some(split) if widest * widest > tolerance * d.length_squared() => {
                pieces.push((split, b));
                pieces.push((a, split));
            }
            _ => corners.push(contour[a]),
        }
    }
    drop_straight_corners(corners, tolerance)
}

/// The corners of the closed `contour` simplified with a tolerance of
/// `fraction` of its length (OpenCV's `arcLength`, closed).
fn contour_corners(contour: &[Vec2], fraction: f32) -> Vec<Vec2> {
    let perimeter: f32 = (0..contour.len())
        .map(|k| contour[k].distance(contour[(k + 1) % contour.len()]))
        .sum();
    simplify_closed(contour, fraction * perimeter)
}

/// The last pass of [`simplify_closed`], on the closed polygon `corners`,
/// in place as OpenCV does it (a dropped corner's successor is written
/// over it and becomes the next line's start); `tolerance` is the squared
/// epsilon.
fn drop_straight_corners(mut corners: Vec<Vec2>, tolerance: f64) -> Vec<Vec2> {
    let count = corners.len();
    let next = |k: usize| (k + 1) % count;
    let mut kept = count;
    let mut read = count - 1;
    let mut start = corners[read];
    read = next(read);
    let mut write = read;
    let mut middle = corners[read];
    read = next(read);
    let mut i = 0;
    while i < count && kept > 2 {
        let end = corners[read];
        read = next(read);
        let (d, q) = ((end - start).as_dvec2(), (middle - start).as_dvec2());
        let off_line = (q.x * d.y - q.y * d.x).abs();
        let between = q.dot((end - middle).as_dvec2()) >= 0.0;
        if off_line * off_line <= 0.5 * tolerance * d.length_squared()
            && d.x != 0.0
            && d.y != 0.0
            && between
        {
            kept -= 1;
            (corners[write], start) = (end, end);
            write = next(write);
            middle = corners[read];
            read = next(read);
            i += 2;
        } else {
            (corners[write], start) = (middle, middle);
            write = next(write);
            middle = end;
            i += 1;
        }
    }
    corners.truncate(kept);
    corners
}

/// The support line of `hull` with outward normal at angle `angle`: (normal, offset).
fn support(hull: &[Vec2], angle: f32) -> (Vec2, f32) {
    let n = Vec2::from_angle(angle);
    (n, hull.iter().map(|p| p.dot(n)).fold(f32::MIN, f32::max))
}

/// The triangle bounded by three support lines, if their normals surround the origin.
fn triangle(hull: &[Vec2], angles: [f32; 3]) -> Option<[Vec2; 3]> {
    let mut sorted = angles.map(|a| a.rem_euclid(std::f32::consts::TAU));
    sorted.sort_by(f32::total_cmp);
    let gaps = [
        sorted[1] - sorted[0],
        sorted[2] - sorted[1],
        sorted[0] + std::f32::consts::TAU - sorted[2],
    ];
    if gaps.iter().any(|g| *g >= std::f32::consts::PI - 1e-4) {
        return None;
    }
    let lines = sorted.map(|a| support(hull, a));
    let meet = |(n1, h1): (Vec2, f32), (n2, h2): (Vec2, f32)| {
        let det = n1.perp_dot(n2);
        Vec2::new(h1 * n2.y - h2 * n1.y, n1.x * h2 - n2.x * h1) / det
    };
    Some([
        meet(lines[0], lines[1]),
        meet(lines[1], lines[2]),
        meet(lines[2], lines[0]),
    ])
}

fn area(t: &[Vec2; 3]) -> f32 {
    0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs()
}

/// The minimal-area triangle enclosing a convex polygon: one side lies on a
/// polygon edge (Klee and Laskowski); the other two support angles are found
/// by a 1-degree search, then refined.
fn minimal_enclosing_triangle(hull: &[Vec2]) -> Option<[Vec2; 3]> {
    if hull.len() < 3 {
        return None;
    }
    let step = 1f32.to_radians();
    let mut best: Option<([f32; 3], f32)> = None;
    let consider = |angles: [f32; 3], best: &mut Option<([f32; 3], f32)>| {
        if let Some(t) = triangle(hull, angles) {
            let a = area(&t);
            if a.is_finite() && best.is_none_or(|(_, b)| a < b) {
                *best = Some((angles, a));
            }
        }
    };
    for k in 0..hull.len() {
        let edge = hull[(k + 1) % hull.len()] - hull[k];
        let flush = (-edge.perp()).to_angle();
        for i in 1..180 {
            for j in (i + 1)..360 {
                consider(
                    [flush, flush + i as f32 * step, flush + j as f32 * step],
                    &mut best,
                );
            }
        }
    }
    let (mut angles, _) = best?;
    let mut delta = step;
    while delta > 1e-5 {
        let mut improved = false;
        for which in 1..3 {
            for sign in [-1.0, 1.0] {
                let mut trial = angles;
                trial[which] += sign * delta;
                let before = best.map(|b| b.1);
                consider(trial, &mut best);
                if best.map(|b| b.1) != before {
                    angles = trial;
                    improved = true;
                }
            }
        }
        if !improved {
            delta *= 0.5;
        }
    }
    triangle(hull, angles)
}

/// Pixel counts of a mask against a triangle drawn on the same pixels.
struct Overlap {
    /// Pixels in both.
    both: usize,
    /// Pixels in either.
    either: usize,
    /// Pixels in the triangle.
    triangle: usize,
}

impl Overlap {
    /// Counts `pixels`, each (in the mask, in the triangle).
    fn of(pixels: impl Iterator<Item = (bool, bool)>) -> Self {
        pixels.fold(
            Overlap {
                both: 0,
                either: 0,
                triangle: 0,
            },
            |o, (m, t)| Overlap {
                both: o.both + (m && t) as usize,
                either: o.either + (m || t) as usize,
                triangle: o.triangle + t as usize,
            },
        )
    }

    /// Intersection over union.
    fn iou(&self) -> f32 {
        self.both as f32 / self.either.max(1) as f32
    }
}

fn inside_triangle(p: Vec2, t: &[Vec2; 3]) -> bool {
    let s = [0, 1, 2].map(|k| (t[(k + 1) % 3] - t[k]).perp_dot(p - t[k]));
    s.iter().all(|v| *v >= 0.0) || s.iter().all(|v| *v <= 0.0)
}

impl ClothFolding {
    /// Rasterises the particles seen from above: centred (ours) or, for
    /// the released rule, from the minimum less the padding, on whole pixels.
    fn raster(&self, rule: ClothRule, x: &[Vec3]) -> Mask {
        let side = self.resolution;
        let (lo, hi) = x.iter().fold(
            (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(p.truncate()), hi.max(p.truncate())),
        );
        // Ours centres a square span on the particles; the released code starts
        // it at the minimum less the padding and puts particles on whole pixels.
        let (origin, scale) = match rule {
            ClothRule::Ours => {
                let span = (hi - lo).max_element().max(1e-6) * (1.0 + 2.0 * self.padding);
                (
                    0.5 * (lo + hi) - Vec2::splat(0.5 * span),
                    side as f32 / span,
                )
            }
            ClothRule::Released => {
                let span = (hi - lo).max(Vec2::splat(1e-6));
                let full = (span * (1.0 + 2.0 * self.padding)).max_element().max(1e-6);
                (lo - self.padding * span, (side - 1) as f32 / full)
            }
        };
        let last = Vec2::splat((side - 1) as f32);
        let to_pixel = |p: Vec3| {
            let c = (p.truncate() - origin) * scale;
            match rule {
                ClothRule::Ours => c,
                ClothRule::Released => {
                    let c = Vec2::new(c.x.round_ties_even(), c.y.round_ties_even());
                    c.clamp(Vec2::ZERO, last) + Vec2::splat(0.5)
                }
            }
        };
        let mut mask = Mask {
            side,
            on: vec![false; side * side],
        };
        let r = self.dot_radius;
        for p in x {
            let c = to_pixel(*p);
            let (x0, x1) = (
                (c.x - r).floor().max(0.0) as usize,
                ((c.x + r).ceil() as usize).min(side - 1),
            );
            let (y0, y1) = (
                (c.y - r).floor().max(0.0) as usize,
                ((c.y + r).ceil() as usize).min(side - 1),
            );
            for py in y0..=y1 {
                for px in x0..=x1 {
                    if Vec2::new(px as f32 + 0.5, py as f32 + 0.5).distance(c) <= r {
                        mask.on[py * side + px] = true;
                    }
                }
            }
        }
        mask
    }

    /// Ours: IoU and area ratio of `piece` (of `size` pixels) against the
    /// whole triangle `tri`, on a canvas that holds both, the triangle's
    /// area from its vertices.
    fn fit_whole(&self, piece: &Mask, size: usize, tri: &[Vec2; 3]) -> (f32, f32) {
        let lo = tri.iter().fold(Vec2::ZERO, |lo, v| lo.min(*v)).floor();
        let hi = tri
            .iter()
            .fold(Vec2::splat(self.resolution as f32), |hi, v| hi.max(*v))
            .ceil();
        let pixels = (lo.y as isize..hi.y as isize).flat_map(|py| {
            (lo.x as isize..hi.x as isize).map(move |px| {
                let t = inside_triangle(Vec2::new(px as f32 + 0.5, py as f32 + 0.5), tri);
                (piece.get(px, py) == Some(true), t)
            })
        });
        let overlap = Overlap::of(pixels);
        (overlap.iou(), size as f32 / area(tri))
    }

    /// The released code's: the triangle's vertices rounded to whole pixels
    /// (half to even, as numpy rounds) and filled on the raster as OpenCV's
    /// `fillConvexPoly` fills it, so clipped; its area the pixels it covers.
    fn fit_on_raster(&self, piece: &Mask, size: usize, tri: &[Vec2; 3]) -> (f32, f32) {
        // Pixel centres here are OpenCV's whole coordinates plus a half;
        // OpenCV's corners are 32-bit, so far ones are held within 1e9.
        let whole = |c: f32| c.round_ties_even().clamp(-1.0e9, 1.0e9) as i64;
        let corners = tri.map(|v| [whole(v.x - 0.5), whole(v.y - 0.5)]);
        let drawn = fill_convex_polygon(&corners, self.resolution);
        let overlap = Overlap::of(piece.on.iter().copied().zip(drawn));
        (overlap.iou(), size as f32 / overlap.triangle.max(1) as f32)
    }

    /// Evaluates the final frame `x` under `rule`.
    pub fn evaluate(&self, rule: ClothRule, x: &[Vec3]) -> ClothFoldingResult {
        let failed = ClothFoldingResult {
            corners: 0,
            iou: 0.0,
            area_ratio: 0.0,
            min_iou: self.min_iou,
            min_area_ratio: self.min_area_ratio,
            success: false,
        };
        if x.is_empty() {
            return failed;
        }
        let mask = self
            .raster(rule, x)
            .filter(self.close, true, false)
            .filter(self.close, false, true);
        let mask = mask
            .filter(self.open, false, true)
            .filter(self.open, true, false);
        let (piece, size) = mask.largest_component();
        let contour = piece.contour();
        if size == 0 || contour.len() < 3 {
            return failed;
        }
        let corners = contour_corners(&contour, self.simplify).len();
        let Some(tri) = minimal_enclosing_triangle(&convex_hull(&contour)) else {
            return failed;
        };
        let (iou, area_ratio) = match rule {
            ClothRule::Ours => self.fit_whole(&piece, size, &tri),
            ClothRule::Released => self.fit_on_raster(&piece, size, &tri),
        };
        let success =
            (3..=4).contains(&corners) && iou >= self.min_iou && area_ratio >= self.min_area_ratio;
        ClothFoldingResult {
            corners,
            iou,
            area_ratio,
            min_iou: self.min_iou,
            min_area_ratio: self.min_area_ratio,
            success,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of particles over the part of a square of side 0.3 m where `keep(u, v)` holds (u, v in [0, 1]).
    fn sheet(keep: impl Fn(f32, f32) -> bool) -> Vec<Vec3> {
        let n = 60;
        (0..=n)
            .flat_map(|i| (0..=n).map(move |j| (i as f32 / n as f32, j as f32 / n as f32)))
            .filter(|&(u, v)| keep(u, v))
            .map(|(u, v)| Vec3::new(0.4 + 0.3 * u, 0.3 * v, 0.002))
            .collect()
    }

    #[test]
    fn a_triangle_fold_succeeds() {
        // Folded along the diagonal: the sheet covers the triangle below it.
        let result = ClothFolding::default().evaluate(ClothRule::Ours, &sheet(|u, v| v <= u));
        println!("triangle: {result:?}");
        assert!(result.success, "{result:?}");
        assert_eq!(result.corners, 3);
        assert!(result.iou > 0.9 && result.area_ratio > 0.9, "{result:?}");
    }

    #[test]
    fn a_flat_sheet_and_a_rectangle_fold_fail() {
        let flat = ClothFolding::default().evaluate(ClothRule::Ours, &sheet(|_, _| true));
        println!("flat: {flat:?}");
        assert!(!flat.success, "{flat:?}");
        // The released code's pitfall: on a canvas holding the whole triangle the square scores about 0.5.
        assert!(flat.iou < 0.6, "{flat:?}");
        let rectangle = ClothFolding::default().evaluate(ClothRule::Ours, &sheet(|_, v| v <= 0.5));
        println!("rectangle: {rectangle:?}");
        assert!(!rectangle.success, "{rectangle:?}");
        assert_eq!(rectangle.corners, 4);
    }

    #[test]
    fn the_released_rule_passes_a_flat_square_sheet_and_a_triangle_fold() {
        let criterion = ClothFolding::default();
        let flat = criterion.evaluate(ClothRule::Released, &sheet(|_, _| true));
        println!("flat, released: {flat:?}");
        // Clipped to the raster, the square's enclosing triangle scores about 0.88 (pipeline.md).
        assert!(flat.success && flat.iou > 0.8, "{flat:?}");
        let folded = criterion.evaluate(ClothRule::Released, &sheet(|u, v| v <= u));
        assert!(folded.success, "{folded:?}");
        let strip = criterion.evaluate(ClothRule::Released, &sheet(|u, v| v <= 0.05 || u <= 0.05));
        assert!(!strip.success, "an L of two thin strips: {strip:?}");
    }

    #[test]
    fn the_released_rule_scores_a_fold_as_opencv_does() {
        // The released rule run with OpenCV 5.1 (cv2.circle, morphologyEx,
        // findContours, approxPolyDP, minEnclosingTriangle, fillConvexPoly)
        // on the same particles: corners, IoU (= cover, the mask lying
        // inside its triangle). The second triangle reaches past the raster.
        let criterion = ClothFolding::default();
        let folded = sheet(|u, v| v <= u);
        let skewed = sheet(|u, v| v <= 0.7 * u + 0.2 + 0.5 / 60.0 && u + v >= 0.3 + 0.5 / 60.0);
        for (particles, corners, opencv) in [(folded, 3, 0.997_816_85), (skewed, 4, 0.895_012_2)] {
            let result = criterion.evaluate(ClothRule::Released, &particles);
            assert_eq!(result.corners, corners, "{result:?}");
            assert!(
                (result.iou - opencv).abs() < 1e-6,
                "{result:?} against {opencv}"
            );
            assert!((result.area_ratio - opencv).abs() < 1e-6, "{result:?}");
        }
    }

    #[test]
    fn the_enclosing_triangle_of_a_square_has_twice_its_area() {
        let square = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let t = minimal_enclosing_triangle(&square).unwrap();
        assert!((area(&t) - 2.0).abs() < 1e-3, "{t:?}: {}", area(&t));
        // Every corner is inside or on the triangle (to rounding).
        let orientation = (t[1] - t[0]).perp_dot(t[2] - t[0]).signum();
        for p in square {
            for k in 0..3 {
                let side = (t[(k + 1) % 3] - t[k]).perp_dot(p - t[k]) * orientation;
                assert!(side > -1e-4, "{p} outside {t:?}");
            }
        }
    }

    /// The mask drawn by `rows` ('#' on), on a square raster as wide as they are long.
    fn mask(rows: &[&str]) -> Mask {
        let side = rows.len();
        let on = rows
            .iter()
            .flat_map(|r| {
                format!("{r:.<side$}")
                    .chars()
                    .map(|c| c == '#')
                    .collect::<Vec<_>>()
            })
            .collect();
        Mask { side, on }
    }

    /// Pixel centres of whole-pixel coordinates.
    fn centres(points: &[[i32; 2]]) -> Vec<Vec2> {
        points
            .iter()
            .map(|&[x, y]| Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
            .collect()
    }

    #[test]
    fn the_contour_is_opencvs_from_the_same_first_pixel() {
        let mut rows = vec![""; 10];
        rows[2..6].fill("...#####");
        // What OpenCV's findContours (external, no approximation) gives.
        let expected = [
            [3, 2],
            [3, 3],
            [3, 4],
            [3, 5],
            [4, 5],
            [5, 5],
            [6, 5],
            [7, 5],
            [7, 4],
            [7, 3],
            [7, 2],
            [6, 2],
            [5, 2],
            [4, 2],
        ];
        assert_eq!(mask(&rows).contour(), centres(&expected));
    }

    #[test]
    fn the_simplification_is_opencvs() {
        // A square traced from the middle of its top edge: the first point is
        // no corner, and OpenCV's approxPolyDP (epsilon 1) keeps four.
        let mut square: Vec<[i32; 2]> = (5..=10).map(|x| [x, 0]).collect();
        square.extend((1..=10).map(|y| [10, y]));
        square.extend((0..=9).rev().map(|x| [x, 10]));
        square.extend((0..=9).rev().map(|y| [0, y]));
        square.extend((1..=4).map(|x| [x, 0]));
        let expected = centres(&[[0, 0], [10, 0], [10, 10], [0, 10]]);
        assert_eq!(simplify_closed(&centres(&square), 1.0), expected);

        // A sliver whose Douglas-Peucker stage keeps five corners and whose
        // last pass drops (9, 6), the line from (12, 9) to (5, 3) passing
        // within epsilon / sqrt(2) of it: OpenCV's four, at 3 % of the
        // perimeter (35.46 pixels).
        let mut rows = vec![""; 20];
        let sliver = [
            ".#####",
            "..#####",
            "...#####",
            "....######",
            ".....######",
            "......######",
            "........#####",
            ".........####",
            "..........###",
            "...........###",
            "............##",
            ".............#",
        ];
        rows[3..15].copy_from_slice(&sliver);
        let contour = mask(&rows).contour();
        let expected = centres(&[[1, 3], [13, 14], [12, 9], [5, 3]]);
        assert_eq!(contour_corners(&contour, 0.03), expected);
    }
}
