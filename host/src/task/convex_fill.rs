//! A convex polygon with whole-pixel vertices filled on a square raster the
//! way OpenCV's `fillConvexPoly` fills it (8-connected outline, no shift),
//! which the released cloth rule calls to draw its triangle: each row's
//! span between the two edges (16-bit fixed point, rounded to the nearest
//! pixel) and the outline drawn as 8-connected lines, clipped to the
//! raster first. Compared with OpenCV 5.1 on 3000 random triangles inside,
//! across and far past a 256 x 256 raster: the same pixels on all
//! (benches/README.md, "The cloth's triangle").

/// Fixed-point fraction bits of the edges' x.
const SHIFT: u32 = 16;
/// Half a pixel in fixed point.
const HALF: i64 = 1 << (SHIFT - 1);

/// The pixels (row-major, `side` x `side`) of the convex polygon with
/// corners `corners` (x, y in pixels, in order around it).
pub fn fill_convex_polygon(corners: &[[i64; 2]], side: usize) -> Vec<bool> {
    let mut on = vec![false; side * side];
    let n = corners.len();
    if n == 0 || side == 0 {
        return on;
    }
    for k in 0..n {
        draw_line(&mut on, side, corners[k], corners[(k + 1) % n]);
    }
    fill_spans(&mut on, side, corners);
    on
}

/// One edge followed down the polygon: the corner it left, its direction
/// round the corners, its x at the current row (fixed point), x's step a
/// row and the row it ends on.
#[derive(Clone, Copy)]
struct Edge {
    corner: usize,
    direction: usize,
    x: i64,
    dx: i64,
    end_y: i64,
}

/// Fills each row between the polygon's left and right edge.
fn fill_spans(on: &mut [bool], side: usize, corners: &[[i64; 2]]) {
    let n = corners.len();
    let (top, _) = corners
        .iter()
        .enumerate()
        .min_by_key(|(_, c)| c[1])
        .expect("at least one corner");
    let y_min = corners[top][1];
    let y_max = corners.iter().map(|c| c[1]).max().unwrap_or(y_min);
    let x_min = corners.iter().map(|c| c[0]).min().unwrap_or(0);
    let x_max = corners.iter().map(|c| c[0]).max().unwrap_or(0);
    let last = side as i64 - 1;
    if n < 3 || x_max < 0 || y_max < 0 || x_min > last || y_min > last {
        return;
    }
    let y_max = y_max.min(last);
    let start = Edge {
        corner: top,
        direction: 1,
        x: -(1 << SHIFT),
        dx: 0,
        end_y: y_min,
    };
    let mut edges = [
        start,
        Edge {
            direction: n - 1,
            ..start
        },
    ];
    let mut left_to_walk = n as i64;
    let mut y = y_min;
    loop {
        for edge in &mut edges {
            if y < edge.end_y {
                continue;
            }
            let mut from = edge.corner;
            let mut to = (from + edge.direction) % n;
            while left_to_walk > 0 {
                left_to_walk -= 1;
                let to_y = corners[to][1];
                if to_y > y {
                    let (xs, xe) = (corners[from][0] << SHIFT, corners[to][0] << SHIFT);
                    edge.end_y = to_y;
                    edge.dx = ((xe - xs) * 2 + (to_y - y)) / (2 * (to_y - y));
                    edge.x = xs;
                    edge.corner = to;
                    break;
                }
                from = to;
                to = (to + edge.direction) % n;
            }
        }
        if left_to_walk < 0 {
            break;
        }
        if y >= 0 {
            let (left, right) = if edges[0].x > edges[1].x {
                (edges[1], edges[0])
            } else {
                (edges[0], edges[1])
            };
            let x1 = (left.x + HALF) >> SHIFT;
            let x2 = (right.x + HALF) >> SHIFT;
            if x2 >= 0 && x1 <= last {
                let row = y as usize * side;
                for x in x1.max(0)..=x2.min(last) {
                    on[row + x as usize] = true;
                }
            }
        }
        for edge in &mut edges {
            edge.x += edge.dx;
        }
        y += 1;
        if y > y_max {
            break;
        }
    }
}

/// Draws the 8-connected line from `a` to `b`, clipped to the raster first
/// (OpenCV's `clipLine`, then its line iterator, left to right).
fn draw_line(on: &mut [bool], side: usize, a: [i64; 2], b: [i64; 2]) {
    let Some((a, b)) = clip_line(side as i64, a, b) else {
        return;
    };
    let (a, b) = if b[0] < a[0] { (b, a) } else { (a, b) };
    let (mut dx, mut dy) = (b[0] - a[0], b[1] - a[1]);
    let step_y = if dy < 0 { -1 } else { 1 };
    dy = dy.abs();
    let steep = dy > dx;
    if steep {
        std::mem::swap(&mut dx, &mut dy);
    }
    let mut error = dx - 2 * dy;
    let [mut x, mut y] = a;
    for _ in 0..=dx {
        if (0..side as i64).contains(&x) && (0..side as i64).contains(&y) {
            on[y as usize * side + x as usize] = true;
        }
        let minor = error < 0;
        error += -2 * dy + if minor { 2 * dx } else { 0 };
        if steep {
            y += step_y;
            x += minor as i64;
        } else {
            x += 1;
            y += if minor { step_y } else { 0 };
        }
    }
}

/// The part of the segment `a`-`b` on the raster `0..side` (each end moved
/// to the raster's edge as OpenCV's `clipLine` moves it: rows first, then
/// columns, each move taking the other end as already moved), or `None` if
/// it misses it.
fn clip_line(side: i64, mut a: [i64; 2], mut b: [i64; 2]) -> Option<([i64; 2], [i64; 2])> {
    let last = side - 1;
    let code = |[x, y]: [i64; 2]| {
        (x < 0) as u8 | ((x > last) as u8) << 1 | ((y < 0) as u8) << 2 | ((y > last) as u8) << 3
    };
    let (mut ca, mut cb) = (code(a), code(b));
    if ca & cb == 0 && ca | cb != 0 {
        if ca & 12 != 0 {
            move_end(&mut a, b, 1, if ca < 8 { 0 } else { last });
            ca = code(a) & 3;
        }
        if cb & 12 != 0 {
            move_end(&mut b, a, 1, if cb < 8 { 0 } else { last });
            cb = code(b) & 3;
        }
        if ca & cb == 0 && ca | cb != 0 {
            if ca != 0 {
                move_end(&mut a, b, 0, if ca == 1 { 0 } else { last });
                ca = 0;
            }
            if cb != 0 {
                move_end(&mut b, a, 0, if cb == 1 { 0 } else { last });
                cb = 0;
            }
        }
    }
    (ca | cb == 0).then_some((a, b))
}

/// Moves `end` along the line to `other` until its coordinate `axis` is
/// `to`, the other coordinate in truncated double arithmetic as OpenCV's
/// `clipLine` takes it (from which end the differences are taken does not
/// change the result: both only change sign).
fn move_end(end: &mut [i64; 2], other: [i64; 2], axis: usize, to: i64) {
    let across = 1 - axis;
    let (run, rise) = (other[axis] - end[axis], other[across] - end[across]);
    // Multiplied before divided, as OpenCV does.
    end[across] += ((to - end[axis]) as f64 * rise as f64 / run as f64) as i64;
    end[axis] = to;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(on: &[bool]) -> usize {
        on.iter().filter(|p| **p).count()
    }

    #[test]
    fn a_triangle_is_filled_with_its_outline_as_opencv_fills_it() {
        // cv2.fillConvexPoly(np.zeros((8, 8), np.uint8), np.array([[1, 1], [6, 2], [2, 6]]), 1):
        let expected = [
            "........", ".###....", ".######.", ".#####..", "..###...", "..##....", "..#.....",
            "........",
        ];
        let on = fill_convex_polygon(&[[1, 1], [6, 2], [2, 6]], 8);
        let rows: Vec<String> = on
            .chunks(8)
            .map(|r| r.iter().map(|p| if *p { '#' } else { '.' }).collect())
            .collect();
        assert_eq!(rows, expected);
    }

    #[test]
    fn a_triangle_past_the_raster_is_clipped_as_opencv_clips_it() {
        // cv2.fillConvexPoly on 256 x 256 with [[-120, 300], [130, -40], [400, 210]]: 54304 pixels.
        let on = fill_convex_polygon(&[[-120, 300], [130, -40], [400, 210]], 256);
        assert_eq!(count(&on), 54304);
        // A corner 1e9 pixels away: 51200 pixels, as OpenCV fills it.
        let far = fill_convex_polygon(&[[0, 0], [1_000_000_000, 5], [0, 200]], 256);
        assert_eq!(count(&far), 51200);
        // Wholly outside: nothing.
        assert_eq!(
            count(&fill_convex_polygon(&[[-9, -9], [-2, -9], [-5, -1]], 16)),
            0
        );
    }
}
