//! [`TriMesh`]: positions in mm (`f64`) and `u32` triangles, with optional per-vertex colour and
//! quality and per-triangle labels (OBJ groups). The frame of the positions is the frame of the file
//! or computation they came from; callers document it.

use crate::MeshError;
use jawcad_core::{Aabb, Isometry3, Point3, Vector3};

/// Per-triangle labels: each triangle's index into `names` (OBJ groups, body ids).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FaceLabels {
    /// Label names, indexed by the values of `per_triangle`.
    pub names: Vec<String>,
    /// One entry per triangle.
    pub per_triangle: Vec<u32>,
}

/// The jawcad triangle mesh.
///
/// Invariants, upheld by every constructor and mutator: every index is `< n_vertices()`, every
/// coordinate is finite, and attributes (when present) have one entry per vertex or per triangle.
/// Orientation: counter-clockwise seen from outside is the outward side.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TriMesh {
    positions: Vec<Point3>,
    triangles: Vec<[u32; 3]>,
    colors: Option<Vec<[u8; 4]>>,
    quality: Option<Vec<f64>>,
    labels: Option<FaceLabels>,
}

impl TriMesh {
    /// A mesh from positions (mm) and triangles, checking the invariants.
    pub fn new(positions: Vec<Point3>, triangles: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if positions.len() > u32::MAX as usize {
            return Err(MeshError::TooManyVertices(positions.len()));
        }
        for (i, p) in positions.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                return Err(MeshError::NonFinite { vertex: i, x: p.x, y: p.y, z: p.z });
            }
        }
        let n = positions.len();
        for (t, tri) in triangles.iter().enumerate() {
            for &index in tri {
                if index as usize >= n {
                    return Err(MeshError::IndexOutOfRange { triangle: t, index, n_vertices: n });
                }
            }
        }
        Ok(TriMesh { positions, triangles, colors: None, quality: None, labels: None })
    }

    /// A mesh from parts the caller has already validated (indices in range, finite coordinates).
    /// Checked in debug builds. For use inside jawcad's own algorithms, which construct valid data.
    pub fn from_parts_trusted(positions: Vec<Point3>, triangles: Vec<[u32; 3]>) -> Self {
        debug_assert!(triangles.iter().flatten().all(|&i| (i as usize) < positions.len()));
        TriMesh { positions, triangles, colors: None, quality: None, labels: None }
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Vertex positions (mm).
    pub fn positions(&self) -> &[Point3] {
        &self.positions
    }

    /// Mutable vertex positions. The count cannot change, so indices stay valid; callers must keep
    /// coordinates finite.
    pub fn positions_mut(&mut self) -> &mut [Point3] {
        &mut self.positions
    }

    /// Triangles as vertex index triples.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The corners of triangle `t`.
    #[inline]
    pub fn triangle(&self, t: usize) -> [Point3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// Per-vertex RGBA colours, if any.
    pub fn vertex_colors(&self) -> Option<&[[u8; 4]]> {
        self.colors.as_deref()
    }

    /// Per-vertex scalar "quality" (distance, stress, ...), if any.
    pub fn vertex_quality(&self) -> Option<&[f64]> {
        self.quality.as_deref()
    }

    /// Per-triangle labels, if any.
    pub fn face_labels(&self) -> Option<&FaceLabels> {
        self.labels.as_ref()
    }

    /// Sets or clears per-vertex colours.
    pub fn set_vertex_colors(&mut self, c: Option<Vec<[u8; 4]>>) -> Result<(), MeshError> {
        if let Some(v) = &c {
            check_len("vertex colours", v.len(), self.positions.len())?;
        }
        self.colors = c;
        Ok(())
    }

    /// Sets or clears per-vertex quality.
    pub fn set_vertex_quality(&mut self, q: Option<Vec<f64>>) -> Result<(), MeshError> {
        if let Some(v) = &q {
            check_len("vertex quality", v.len(), self.positions.len())?;
        }
        self.quality = q;
        Ok(())
    }

    /// Sets or clears per-triangle labels.
    pub fn set_face_labels(&mut self, l: Option<FaceLabels>) -> Result<(), MeshError> {
        if let Some(v) = &l {
            check_len("face labels", v.per_triangle.len(), self.triangles.len())?;
            if let Some(&bad) = v.per_triangle.iter().find(|&&i| i as usize >= v.names.len()) {
                return Err(MeshError::Unsupported(format!(
                    "face label {bad} has no name ({} names)",
                    v.names.len()
                )));
            }
        }
        self.labels = l;
        Ok(())
    }

    /// Takes the mesh apart into positions and triangles (attributes dropped).
    pub fn into_parts(self) -> (Vec<Point3>, Vec<[u32; 3]>) {
        (self.positions, self.triangles)
    }

    /// Bounding box; `None` for a mesh without vertices.
    pub fn bounding_box(&self) -> Option<Aabb> {
        Aabb::from_points(self.positions.iter().copied())
    }

    /// Unnormalised normal of triangle `t` (length = twice its area), by the right-hand rule.
    #[inline]
    pub fn face_normal_scaled(&self, t: usize) -> Vector3 {
        let [a, b, c] = self.triangle(t);
        (b - a).cross(&(c - a))
    }

    /// Total surface area (mm²).
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| 0.5 * self.face_normal_scaled(t).norm()).sum()
    }

    /// Signed enclosed volume (mm³) by the divergence theorem; positive for a closed, outward mesh.
    /// Evaluated relative to the bounding-box centre, which keeps round-off small far from the origin.
    pub fn signed_volume(&self) -> f64 {
        let Some(bb) = self.bounding_box() else { return 0.0 };
        let o = bb.center();
        let mut v = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(t);
            v += (a - o).dot(&(b - o).cross(&(c - o)));
        }
        v / 6.0
    }

    /// Area-weighted vertex normals (unit; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<Vector3> {
        let mut n = vec![Vector3::zeros(); self.positions.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            let fnrm = self.face_normal_scaled(t);
            for &i in tri {
                n[i as usize] += fnrm;
            }
        }
        for v in &mut n {
            let l = v.norm();
            if l > 0.0 {
                *v /= l;
            }
        }
        n
    }

    /// Applies a rigid motion to every position.
    pub fn transform(&mut self, iso: &Isometry3) {
        for p in &mut self.positions {
            *p = iso * *p;
        }
    }

    /// Appends another mesh (its indices shifted); attributes are kept only when both have them.
    pub fn append(&mut self, other: &TriMesh) {
        let off = self.positions.len() as u32;
        let nt = self.triangles.len();
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + off, t[1] + off, t[2] + off]));
        self.colors = match (self.colors.take(), &other.colors) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            _ => None,
        };
        self.quality = match (self.quality.take(), &other.quality) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            _ => None,
        };
        self.labels = match (self.labels.take(), &other.labels) {
            (Some(mut a), Some(b)) => {
                let base = a.names.len() as u32;
                a.names.extend(b.names.iter().cloned());
                a.per_triangle.extend(b.per_triangle.iter().map(|l| l + base));
                Some(a)
            }
            _ => None,
        };
        debug_assert!(self
            .labels
            .as_ref()
            .is_none_or(|l| l.per_triangle.len() == nt + other.triangles.len()));
    }

    /// Keeps the triangles for which `keep[t]` is true (labels follow); vertices are untouched.
    pub fn retain_triangles(&mut self, keep: &[bool]) {
        assert_eq!(keep.len(), self.triangles.len(), "retain_triangles: mask length");
        let mut k = keep.iter();
        self.triangles.retain(|_| *k.next().unwrap_or(&false));
        if let Some(l) = &mut self.labels {
            let mut k = keep.iter();
            l.per_triangle.retain(|_| *k.next().unwrap_or(&false));
        }
    }

    /// Replaces the triangle list (labels are dropped unless the count is unchanged).
    pub fn set_triangles(&mut self, triangles: Vec<[u32; 3]>) -> Result<(), MeshError> {
        let n = self.positions.len();
        for (t, tri) in triangles.iter().enumerate() {
            for &index in tri {
                if index as usize >= n {
                    return Err(MeshError::IndexOutOfRange { triangle: t, index, n_vertices: n });
                }
            }
        }
        if triangles.len() != self.triangles.len() {
            self.labels = None;
        }
        self.triangles = triangles;
        Ok(())
    }

    /// Removes vertices no triangle uses, renumbering the triangles. Returns the old→new map
    /// (`u32::MAX` for removed vertices).
    pub fn remove_unreferenced_vertices(&mut self) -> Vec<u32> {
        let n = self.positions.len();
        let mut used = vec![false; n];
        for &i in self.triangles.iter().flatten() {
            used[i as usize] = true;
        }
        let mut map = vec![u32::MAX; n];
        let mut next = 0u32;
        for i in 0..n {
            if used[i] {
                map[i] = next;
                self.positions[next as usize] = self.positions[i];
                if let Some(c) = &mut self.colors {
                    c[next as usize] = c[i];
                }
                if let Some(q) = &mut self.quality {
                    q[next as usize] = q[i];
                }
                next += 1;
            }
        }
        self.positions.truncate(next as usize);
        if let Some(c) = &mut self.colors {
            c.truncate(next as usize);
        }
        if let Some(q) = &mut self.quality {
            q.truncate(next as usize);
        }
        for t in &mut self.triangles {
            for i in t.iter_mut() {
                *i = map[*i as usize];
            }
        }
        map
    }
}

fn check_len(name: &'static str, got: usize, expected: usize) -> Result<(), MeshError> {
    if got == expected {
        Ok(())
    } else {
        Err(MeshError::AttributeLength { name, got, expected })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> TriMesh {
        crate::primitives::unit_tetrahedron()
    }

    #[test]
    fn tetrahedron_volume_and_area_match_closed_form() {
        let m = tetra();
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
        // Three right isoceles faces of area 1/2 and one equilateral face of side sqrt 2.
        let expected = 1.5 + 3f64.sqrt() / 4.0 * 2.0;
        assert!((m.area() - expected).abs() < 1e-14);
    }

    #[test]
    fn constructor_rejects_bad_indices_and_non_finite() {
        let e = TriMesh::new(vec![Point3::origin()], vec![[0, 0, 1]]).unwrap_err();
        assert!(matches!(e, MeshError::IndexOutOfRange { triangle: 0, index: 1, .. }));
        let e = TriMesh::new(vec![Point3::new(f64::NAN, 0.0, 0.0)], vec![]).unwrap_err();
        assert!(matches!(e, MeshError::NonFinite { vertex: 0, .. }));
    }

    #[test]
    fn unreferenced_vertices_are_removed_and_indices_renumbered() {
        let mut m = tetra();
        let mut p = m.positions().to_vec();
        p.insert(0, Point3::new(9.0, 9.0, 9.0));
        let t: Vec<_> = m.triangles().iter().map(|t| [t[0] + 1, t[1] + 1, t[2] + 1]).collect();
        m = TriMesh::new(p, t).unwrap();
        let map = m.remove_unreferenced_vertices();
        assert_eq!(map[0], u32::MAX);
        assert_eq!(m, tetra());
    }
}
