//! Camera images as the image policy sees them: both cameras shrunk to the
//! policy's size by averaging the source pixels each target pixel covers,
//! stored channel-first (camera, channel, row, column) as bytes, and
//! scaled to [-0.5, 0.5] when they enter the network.

use serde::{Deserialize, Serialize};

/// Cameras the image policy sees (the front and the wrist camera).
pub const CAMERA_COUNT: usize = 2;

/// The size of the images a policy sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSize {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
}

impl ImageSize {
    /// The image policy's default: 96 x 56, about a ninth of the cameras' 848 x 480 each way.
    pub const DEFAULT: ImageSize = ImageSize {
        width: 96,
        height: 56,
    };

    /// Bytes of one camera's image, channel-first.
    pub fn camera_bytes(&self) -> usize {
        3 * self.width * self.height
    }

    /// Bytes of one frame: every camera's image.
    pub fn frame_bytes(&self) -> usize {
        CAMERA_COUNT * self.camera_bytes()
    }
}

impl std::fmt::Display for ImageSize {
    /// `WIDTHxHEIGHT`, as it is written on the command line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

impl std::str::FromStr for ImageSize {
    type Err = String;

    /// Reads `WIDTHxHEIGHT`, each a positive multiple of 8 (the encoder
    /// halves the image three times).
    fn from_str(s: &str) -> Result<Self, String> {
        let parsed = s
            .split_once('x')
            .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
        let fits = |side: usize| side > 0 && side.is_multiple_of(8);
        match parsed {
            Some((width, height)) if fits(width) && fits(height) => Ok(Self { width, height }),
            _ => Err(format!(
                "image size `{s}` is not WIDTHxHEIGHT with both positive multiples of 8 (for example 96x56)"
            )),
        }
    }
}

/// `rgb` (`from` pixels, row after row, three bytes each) shrunk or grown
/// to `to`, written channel-first into `out` (one camera's bytes): each
/// target pixel the mean of the source pixels it covers (the nearest one
/// when it covers none).
pub fn shrink(rgb: &[u8], from: (usize, usize), to: ImageSize, out: &mut [u8]) {
    let span = |t: usize, target: usize, source: usize| {
        let start = t * source / target;
        let end = ((t + 1) * source / target).max(start + 1).min(source);
        start..end
    };
    let plane = to.width * to.height;
    for ty in 0..to.height {
        let rows = span(ty, to.height, from.1);
        for tx in 0..to.width {
            let columns = span(tx, to.width, from.0);
            let mut sum = [0u32; 3];
            for y in rows.clone() {
                for x in columns.clone() {
                    let p = 3 * (y * from.0 + x);
                    for c in 0..3 {
                        sum[c] += rgb[p + c] as u32;
                    }
                }
            }
            let count = (rows.len() * columns.len()) as u32;
            for c in 0..3 {
                out[c * plane + ty * to.width + tx] = ((sum[c] + count / 2) / count) as u8;
            }
        }
    }
}

/// Image bytes scaled for the network: `v / 255 - 0.5`.
pub fn to_network(bytes: &[u8], out: &mut Vec<f32>) {
    out.extend(bytes.iter().map(|&v| v as f32 / 255.0 - 0.5));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shrinking_averages_the_covered_pixels_channel_first() {
        // 4 x 2 pixels: the left half red 200, the right half green 100.
        let mut rgb = Vec::new();
        for _ in 0..2 {
            for x in 0..4 {
                rgb.extend(if x < 2 { [200, 0, 0] } else { [0, 100, 0] });
            }
        }
        let to = ImageSize {
            width: 2,
            height: 1,
        };
        let mut out = vec![0; to.camera_bytes()];
        shrink(&rgb, (4, 2), to, &mut out);
        // Red plane, then green, then blue.
        assert_eq!(out, [200, 0, 0, 100, 0, 0]);
        let big = ImageSize {
            width: 8,
            height: 4,
        };
        let mut grown = vec![0; big.camera_bytes()];
        shrink(&rgb, (4, 2), big, &mut grown);
        assert_eq!(grown[0], 200, "the nearest pixel when growing");
        assert!("96x56".parse::<ImageSize>().is_ok());
        assert!("96x54".parse::<ImageSize>().is_err());
    }
}
