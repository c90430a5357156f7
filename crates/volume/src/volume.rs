//! [`Volume<T>`]: a 3-D grid of voxels with spacing, origin and direction.
//!
//! Frames: voxel index `(i, j, k)` (i fastest in memory) maps to patient LPS millimetres by
//! `p = origin + direction · diag(spacing) · (i, j, k)ᵀ`; the columns of `direction` are the unit
//! directions of the i, j and k axes in LPS (DICOM's row, column and slice directions).

use jawcad_core::{Matrix3, Point3, Vector3};

/// What is wrong with a volume's description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VolumeError {
    /// A dimension is zero, or the voxel count overflows.
    #[error("bad dimensions {0:?}")]
    Dimensions([usize; 3]),
    /// Data length does not match the dimensions.
    #[error("data has {got} voxels, dimensions {dims:?} need {expected}")]
    DataLength {
        /// Dimensions.
        dims: [usize; 3],
        /// Voxels given.
        got: usize,
        /// Voxels needed.
        expected: usize,
    },
    /// A spacing is not finite and positive.
    #[error("spacing {0:?} must be finite and positive (mm)")]
    Spacing([f64; 3]),
    /// The direction matrix is not orthonormal.
    #[error("direction matrix is not orthonormal")]
    Direction,
}

/// A voxel volume in patient LPS. `data[i + nx·(j + ny·k)]` is voxel `(i, j, k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume<T> {
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: Point3,
    direction: Matrix3,
    data: Vec<T>,
}

impl<T: Copy> Volume<T> {
    /// A volume with every voxel `value`, origin at 0 and identity direction.
    pub fn filled(dims: [usize; 3], spacing_mm: [f64; 3], value: T) -> Result<Self, VolumeError> {
        let n = voxel_count(dims)?;
        Self::from_data(dims, spacing_mm, Point3::origin(), Matrix3::identity(), vec![value; n])
    }

    /// A volume from its parts, checked.
    pub fn from_data(
        dims: [usize; 3],
        spacing_mm: [f64; 3],
        origin_lps: Point3,
        direction: Matrix3,
        data: Vec<T>,
    ) -> Result<Self, VolumeError> {
        let n = voxel_count(dims)?;
        if data.len() != n {
            return Err(VolumeError::DataLength { dims, got: data.len(), expected: n });
        }
        if spacing_mm.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(VolumeError::Spacing(spacing_mm));
        }
        let should_be_identity = direction.transpose() * direction;
        if !(should_be_identity - Matrix3::identity()).iter().all(|e| e.abs() < 1e-6) {
            return Err(VolumeError::Direction);
        }
        Ok(Volume { dims, spacing: spacing_mm, origin: origin_lps, direction, data })
    }

    /// Voxel counts along i, j, k.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    /// Voxel spacing (mm) along i, j, k.
    pub fn spacing(&self) -> [f64; 3] {
        self.spacing
    }
    /// LPS position (mm) of voxel (0, 0, 0)'s centre.
    pub fn origin(&self) -> Point3 {
        self.origin
    }
    /// Columns: unit LPS directions of the i, j, k axes.
    pub fn direction(&self) -> &Matrix3 {
        &self.direction
    }
    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.data.len()
    }
    /// Whether there are no voxels (never true for a constructed volume).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// The voxels, i fastest.
    pub fn data(&self) -> &[T] {
        &self.data
    }
    /// Mutable voxels.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }
    /// Linear index of voxel (i, j, k).
    #[inline]
    pub fn linear(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
    /// Voxel (i, j, k); `None` outside.
    #[inline]
    pub fn get(&self, i: usize, j: usize, k: usize) -> Option<T> {
        (i < self.dims[0] && j < self.dims[1] && k < self.dims[2]).then(|| self.data[self.linear(i, j, k)])
    }
    /// Sets the origin (LPS mm).
    pub fn set_origin(&mut self, origin_lps: Point3) {
        self.origin = origin_lps;
    }
    /// A volume of the same geometry holding `f` of every voxel.
    pub fn map<U: Copy + Send, F: Fn(T) -> U + Sync>(&self, f: F) -> Volume<U>
    where
        T: Sync,
    {
        Volume {
            dims: self.dims,
            spacing: self.spacing,
            origin: self.origin,
            direction: self.direction,
            data: self.data.iter().map(|&v| f(v)).collect(),
        }
    }
    /// Continuous voxel index → LPS mm.
    pub fn index_to_lps(&self, ijk: [f64; 3]) -> Point3 {
        let v = Vector3::new(ijk[0] * self.spacing[0], ijk[1] * self.spacing[1], ijk[2] * self.spacing[2]);
        self.origin + self.direction * v
    }
    /// LPS mm → continuous voxel index.
    pub fn lps_to_index(&self, p: &Point3) -> [f64; 3] {
        let v = self.direction.transpose() * (p - self.origin);
        [v.x / self.spacing[0], v.y / self.spacing[1], v.z / self.spacing[2]]
    }
}

fn voxel_count(dims: [usize; 3]) -> Result<usize, VolumeError> {
    if dims.contains(&0) {
        return Err(VolumeError::Dimensions(dims));
    }
    dims[0].checked_mul(dims[1]).and_then(|n| n.checked_mul(dims[2])).ok_or(VolumeError::Dimensions(dims))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_lps_round_trip_with_rotated_direction() {
        // Axes permuted: i along P, j along S, k along L (a right-handed sagittal stack).
        let dir = Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let v =
            Volume::from_data([2, 2, 2], [0.5, 1.0, 2.0], Point3::new(10.0, 20.0, 30.0), dir, vec![0u8; 8])
                .unwrap();
        let p = v.index_to_lps([1.0, 1.0, 1.0]);
        assert_eq!((p.x, p.y, p.z), (12.0, 20.5, 31.0));
        let ijk = v.lps_to_index(&p);
        assert!(ijk.iter().all(|c| (c - 1.0).abs() < 1e-12));
    }

    #[test]
    fn bad_descriptions_are_refused() {
        assert!(matches!(Volume::filled([0, 1, 1], [1.0; 3], 0u8), Err(VolumeError::Dimensions(_))));
        assert!(matches!(Volume::filled([1, 1, 1], [1.0, -1.0, 1.0], 0u8), Err(VolumeError::Spacing(_))));
    }
}
