//! Where an object lies: its bounding box and its longest horizontal axis,
//! the frame the scenes place pins and fingers in.

use glam::Vec3;

use crate::sim::spatial_sort::bounds;

/// An object's box and its long and cross axes (horizontal, unit).
pub struct Frame {
    /// The box's low corner.
    pub low: Vec3,
    /// The box's high corner.
    pub high: Vec3,
    /// The longer of x and y.
    pub long: Vec3,
    /// The other horizontal axis.
    pub cross: Vec3,
}

impl Frame {
    /// The frame of `points`.
    pub fn of(points: &[Vec3]) -> Self {
        let (low, high) = bounds(points);
        let size = high - low;
        let (long, cross) = if size.x >= size.y {
            (Vec3::X, Vec3::Y)
        } else {
            (Vec3::Y, Vec3::X)
        };
        Self {
            low,
            high,
            long,
            cross,
        }
    }

    /// Where `p` lies along the long axis.
    pub fn along(&self, p: Vec3) -> f32 {
        p.dot(self.long)
    }

    /// Where `p` lies along the cross axis.
    pub fn across(&self, p: Vec3) -> f32 {
        p.dot(self.cross)
    }

    /// The low end along the long axis.
    pub fn start(&self) -> f32 {
        self.along(self.low)
    }

    /// The length along the long axis.
    pub fn length(&self) -> f32 {
        self.along(self.high - self.low)
    }

    /// The box's centre.
    pub fn centre(&self) -> Vec3 {
        0.5 * (self.low + self.high)
    }
}
