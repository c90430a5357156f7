//! The one tolerance module. Every epsilon in jawcad lives here, with the reason for its value.
//! No crate defines its own.

/// Relative area below which a triangle counts as degenerate: `area < DEGENERATE_AREA_REL * l_max²`,
/// where `l_max` is the triangle's longest edge. A triangle this thin has an aspect ratio above ~10¹²
/// and no meaningful normal in `f64`.
pub const DEGENERATE_AREA_REL: f64 = 1e-12;

/// Absolute length (mm) below which two points are the same point for tolerant welding
/// (`mesh repair --weld-tolerance` defaults to exact welding; this is the floor the tolerant weld
/// refuses to go under). 1 nm is far below any scanner's or printer's resolution.
pub const LENGTH_EPS_MM: f64 = 1e-6;

/// Angle (degrees) below which two directions are parallel for geometric classification.
pub const ANGLE_EPS_DEG: f64 = 1e-9;

/// Relative tolerance for iterative solvers and fits where the issue gives none.
pub const SOLVER_REL_TOL: f64 = 1e-12;

/// Whether a triangle with twice-area `twice_area` (the length of its edge cross product) and longest
/// edge length² `lmax2` is degenerate by [`DEGENERATE_AREA_REL`]. NaN counts as degenerate.
#[inline]
pub fn is_degenerate_area(twice_area: f64, lmax2: f64) -> bool {
    let nondegenerate = twice_area > 2.0 * DEGENERATE_AREA_REL * lmax2 && lmax2 > 0.0;
    !nondegenerate
}
