//! Axis-aligned bounding boxes in whatever frame their points are in.

use crate::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// An axis-aligned box, `min <= max` component-wise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Point3,
    /// Largest corner.
    pub max: Point3,
}

impl Aabb {
    /// An empty box that any `grow` replaces.
    pub const EMPTY: Aabb = Aabb {
        min: Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
        max: Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    /// The box of a set of points; `None` when there are none.
    pub fn from_points<I: IntoIterator<Item = Point3>>(pts: I) -> Option<Aabb> {
        let mut b = Aabb::EMPTY;
        let mut any = false;
        for p in pts {
            b.grow(&p);
            any = true;
        }
        any.then_some(b)
    }

    /// Whether the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// Extends the box to hold `p`.
    #[inline]
    pub fn grow(&mut self, p: &Point3) {
        self.min = self.min.inf(p);
        self.max = self.max.sup(p);
    }

    /// Extends the box to hold `o`.
    #[inline]
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb { min: self.min.inf(&o.min), max: self.max.sup(&o.max) }
    }

    /// `max - min`.
    pub fn extent(&self) -> Vector3 {
        self.max - self.min
    }

    /// The centre.
    pub fn center(&self) -> Point3 {
        nalgebra::center(&self.min, &self.max)
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f64 {
        self.extent().norm()
    }

    /// Whether the boxes overlap (touching counts).
    #[inline]
    pub fn intersects(&self, o: &Aabb) -> bool {
        self.min.x <= o.max.x
            && o.min.x <= self.max.x
            && self.min.y <= o.max.y
            && o.min.y <= self.max.y
            && self.min.z <= o.max.z
            && o.min.z <= self.max.z
    }

    /// Squared distance from `p` to the box (0 inside).
    #[inline]
    pub fn distance_squared(&self, p: &Point3) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        let dz = (self.min.z - p.z).max(0.0).max(p.z - self.max.z);
        dx * dx + dy * dy + dz * dz
    }

    /// The box grown by `d` on every side.
    pub fn inflated(&self, d: f64) -> Aabb {
        let v = Vector3::new(d, d, d);
        Aabb { min: self.min - v, max: self.max + v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_box_is_euclidean_outside_and_zero_inside() {
        let b = Aabb { min: Point3::new(0.0, 0.0, 0.0), max: Point3::new(1.0, 1.0, 1.0) };
        assert_eq!(b.distance_squared(&Point3::new(0.5, 0.5, 0.5)), 0.0);
        // 3-4-5 triangle from the corner (1, 1, 1).
        assert_eq!(b.distance_squared(&Point3::new(4.0, 5.0, 1.0)), 25.0);
        assert!(Aabb::EMPTY.is_empty());
        assert!(Aabb::from_points(std::iter::empty()).is_none());
    }
}
