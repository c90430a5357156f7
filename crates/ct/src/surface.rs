//! Stage 3: the bone surface of a mask, at the CT's own iso value. Marching cubes on a 0/1 mask puts
//! every vertex half-way between voxel centres (a staircase); on the CT itself it would also give the
//! surfaces of everything the mask left out (the skull, the inner wall of the cortical shell). So the
//! CT is clamped by the mask first: `w = max(v, ⌊iso⌋ + 1)` inside the mask and `w = min(v, ⌊iso⌋)`
//! outside. The inside of `w > iso` is then exactly the mask, and on every grid edge from a mask voxel
//! above the iso value to an outside voxel below it (the true bone boundary) `w` equals the CT, so
//! the vertex is where marching cubes on the CT would put it. Where the mask departs from the
//! threshold (filled cavities, closed notches, a separation cut) the vertex lies on the clamped edge.
//!
//! Marching cubes: `jawcad_volume::isosurface` (closed, edge-manifold, outward, patient LPS mm).

use crate::CtError;
use jawcad_mesh::TriMesh;
use jawcad_volume::isosurface::{isosurface, Inside, IsoOptions};
use jawcad_volume::Volume;
use rayon::prelude::*;

/// Clamps `ct` in place by `mask` for an iso surface at `iso_hu` (see the module documentation).
pub fn clamp_by_mask(ct: &mut Volume<i16>, mask: &Volume<u8>, iso_hu: f64) -> Result<(), CtError> {
    if ct.dims() != mask.dims() {
        return Err(CtError::GridMismatch { mask: mask.dims(), ct: ct.dims() });
    }
    if !(iso_hu.is_finite() && iso_hu >= f64::from(i16::MIN) && iso_hu < f64::from(i16::MAX)) {
        return Err(CtError::BadOption { option: "iso_hu", value: iso_hu, why: "must lie in the i16 range" });
    }
    let t = iso_hu.floor() as i16;
    let t1 = t.saturating_add(1);
    ct.data_mut().par_chunks_mut(1 << 16).zip(mask.data().par_chunks(1 << 16)).for_each(|(c, m)| {
        for (v, &m) in c.iter_mut().zip(m) {
            *v = if m != 0 { (*v).max(t1) } else { (*v).min(t) };
        }
    });
    Ok(())
}

/// The surface of `mask` at the iso value `iso_hu` of `ct` (same grid): see the module documentation.
pub fn surface_from_mask(ct: &Volume<i16>, mask: &Volume<u8>, iso_hu: f64) -> Result<TriMesh, CtError> {
    let mut w = ct.clone();
    clamp_by_mask(&mut w, mask, iso_hu)?;
    Ok(isosurface(&w, &IsoOptions { iso: iso_hu, inside: Inside::Above }))
}

/// The surface of a 0/1 (or label) mask: voxels with a non-zero value are inside, vertices half-way
/// between voxel centres.
pub fn surface_of_mask(mask: &Volume<u8>) -> TriMesh {
    isosurface(mask, &IsoOptions { iso: 0.5, inside: Inside::Above })
}
