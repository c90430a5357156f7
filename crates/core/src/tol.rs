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

/// Smallest fraction of a grid edge (voxels) between an isosurface vertex and either end of its edge.
/// A sample exactly at the iso value (an SDF sampled where the surface passes through a grid point)
/// would otherwise put the vertices of several edges on that one grid point: geometrically coincident
/// vertices and zero-area triangles. Moving a vertex by at most 0.1 % of a voxel is far below the
/// interpolation error of marching cubes itself.
pub const ISO_EDGE_T_MIN: f64 = 1e-3;

/// Relative padding of BVH node boxes: each box grows by this times the mesh's largest absolute
/// coordinate (mm). Closest points and ray hits computed in `f64` can land a few ulps outside the exact
/// box of their triangle; the padding (about 10⁴ ulps) keeps box distances true lower bounds, so that
/// BVH pruning never discards the triangle a brute-force search would pick.
pub const BVH_BOX_PAD_REL: f64 = 1e-12;

/// Step (mm) of the central differences that estimate the gradient of a signed-distance field
/// (phantom landmark projection). With fields of unit slope evaluated in `f64` near 100 mm
/// coordinates, 1e-4 mm balances truncation error (~h²·curvature) against round-off (~1e-16·100/h).
pub const SDF_GRADIENT_STEP_MM: f64 = 1e-4;

/// Relative determinant below which a quadric's 3×3 block counts as singular in quadric-error
/// decimation (`|det A| < QEM_SINGULAR_REL · ‖A‖³`, Frobenius norm): the face planes around the
/// edge are nearly parallel (flat or cylindrical region), the optimal point is ill-determined along
/// the surface, and the optimum along the edge is used instead. 1e-6 means a condition number
/// around 1e6 (planes within ~0.1° of each other) — well above round-off, below real curvature.
pub const QEM_SINGULAR_REL: f64 = 1e-6;

/// Largest absolute difference between the direction cosines (ImageOrientationPatient) of two slices
/// that still counts as the same orientation, and the largest departure from orthonormality accepted
/// from a file's direction cosines or NIfTI affine before it is re-orthonormalised. Scanners print
/// direction cosines with 5–6 decimals; 1e-4 is a tenth of a millidegree's worth above that rounding.
pub const DIRECTION_COSINE_EPS: f64 = 1e-4;

/// Largest relative deviation of any slice-to-slice distance from the mean slice spacing for a DICOM
/// series to count as uniformly spaced (positions are printed with limited decimals; 1 % of a 2 mm
/// slice is 20 µm, well above rounding and well below a missing or duplicated slice).
pub const SLICE_SPACING_REL_TOL: f64 = 1e-2;

/// Difference of dihedral-angle cosines below which two hole triangulations count as equally
/// smooth and the smaller area decides (Liepa's lexicographic weight). Cosines of nearly flat
/// angles carry ~1e-16 of round-off, which must not outvote a real area difference. A cosine
/// difference of 1e-12 is at most 1.4e-6 rad (8e-5°, next to flat) of angle, and far less at larger
/// angles: below any difference that matters for the patch's shape.
pub const DIHEDRAL_COS_TIE: f64 = 1e-12;

/// Smallest |cosine| between the in-plane direction into a surface patch at a boolean seam and the
/// other surface's normal for the seam to decide the patch's inside/outside side. Below it the two
/// surfaces meet (nearly) tangentially (within ~0.06°) and the side is not trusted in `f64`: the
/// boolean reports a degenerate configuration instead of guessing.
pub const BOOLEAN_SEAM_COS_MIN: f64 = 1e-3;

/// Shortest edge (mm) a generated output mesh (a swept plate, a cutter) may have: 1 µm, the issue's
/// bar for printable output (the plate paper's STL had a 7·10⁻⁹ mm edge). Generators refuse
/// parameters that would go under it instead of writing slivers.
pub const MIN_OUTPUT_EDGE_MM: f64 = 1e-3;

/// Relative margin of the boolean's floating-point pre-filter of `orient3d`: a sign computed as
/// `n · (q − p0)` is trusted only where its magnitude exceeds this times `|e1|₁ |e2|₁ |q − p0|₁`.
/// Shewchuk's forward error bound for that expression is about 8 ε ≈ 1.8e-15 times the same
/// product, so 1e-12 leaves a factor of ~500: the filter never decides against the exact predicate,
/// and everything closer falls through to it.
pub const BOOLEAN_FILTER_REL: f64 = 1e-12;

/// Cosine of the largest normal rotation (about 8°) the boolean's seam clean-up accepts for a
/// triangle it flips or whose corner it moves. The clean-up only removes slivers within one nearly
/// flat sheet (its moves are also bounded by `max_move_mm`); a larger rotation means the operation
/// reaches across a crease (the seam itself, a cutter's rim) and could fold the surface.
pub const BOOLEAN_FLAT_COS: f64 = 0.99;

/// Smallest ratio `L_jj² / K_jj` (squared Cholesky pivot over the matrix diagonal) accepted before a
/// stiffness matrix counts as singular (jawcad-fea). A rigid-body motion left free by the supports
/// gives ratios near machine epsilon (~1e-16 times the condition of the rest); a well-posed
/// finite-element model of a few million dofs with stiffness contrasts up to 1e4 stays above 1e-10.
/// 1e-12 separates the two with margin on both sides.
pub const CHOLESKY_PIVOT_REL: f64 = 1e-12;

/// Relative size (to the largest coefficient) below which a term of a linear constraint is treated
/// as zero when choosing the dof that a frictionless support eliminates (jawcad-fea); an equation
/// with no term above it is redundant (already implied by other supports) or contradictory.
pub const CONSTRAINT_COEF_REL: f64 = 1e-12;

/// Relative shortfall of the overlap area below which a slave face of a mortar tie counts as fully
/// covered by the master surface (jawcad-fea `tie`): clipped areas of faces whose edges coincide
/// with master edges carry ~1e-15 of round-off; a face overhanging the master by 1e-6 of its area
/// (a 1 µm strip on a 1 mm face) is treated as covered, anything more falls back to node-to-surface.
pub const MORTAR_COVERAGE_REL: f64 = 1e-6;

/// Relative slack on the squared radius of a morphological ball (`d² ≤ r² · (1 + tol)`): a voxel at
/// exactly the radius (a radius that is a whole multiple of the spacing, e.g. 0.6 mm at 0.3 mm
/// voxels) is in the ball whatever the rounding of `spacing²` in the `f32` distance transform
/// (relative error ~1e-7 per operation). 1e-5 is far above that round-off and far below the next
/// voxel's distance (at least 1/(2·n²) relative for n voxels of radius; n < 200).
pub const MORPH_RADIUS_REL_TOL: f64 = 1e-5;

/// Distance (mm) along the slice normal below which two DICOM slices of one series count as lying at
/// the same position (a duplicated slice, or two acquisitions mixed in one series). Positions are
/// printed with at least 3–6 decimals; 1 µm is above that rounding and far below any slice step.
pub const SLICE_POSITION_EPS_MM: f64 = 1e-3;

/// Ratio of a slice-to-slice step to the series' median step from which the step counts as missing
/// slices rather than uneven spacing: a missing slice doubles the step (ratio 2); 1.5 splits the
/// difference between an unevenly spaced step and a gap of one slice.
pub const MISSING_SLICE_STEP_RATIO: f64 = 1.5;

/// Largest sideways offset of a DICOM slice from the normal through the first slice, as a fraction of
/// the pixel spacing, that still counts as no gantry tilt. Positions are printed with limited decimals
/// (0.005 mm at two decimals, 0.5 % of a 1 mm pixel); an offset of 5 % of a pixel is above that and
/// below anything that shifts a surface visibly.
pub const GANTRY_TILT_SHIFT_PX: f64 = 0.05;

/// Relative tolerance of the contact friction loop (`jawcad_fea::contact`): a sticking pair whose
/// spring force is within `μN·(1 + tol)` still sticks, and the slip forces and directions have
/// settled when they change by less than this fraction. Far above the round-off of a direct solve
/// (~1e-12 relative) and far below any force difference that matters.
pub const FRICTION_REL_TOL: f64 = 1e-9;

/// Largest relative residual `‖b − A x‖/‖b‖` of a low-rank (Sherman–Morrison–Woodbury) update of a
/// Cholesky factorization (`jawcad_fea` contact iterations) for its solution to be accepted; above it
/// the matrix is refactorized. A full direct solve of the shared design-check model reaches ~6e-11.
pub const LOW_RANK_RESIDUAL_REL: f64 = 1e-10;

/// Default sewing tolerance (mm) of `jawcad_spline::cad::sew_patches`: the largest distance between
/// corresponding control points of two patch boundaries (and between two patch corners) for them to
/// count as one edge (one vertex). Neighbouring patches of a fitted network share their boundary
/// control points by construction, so they agree to round-off (~1e-14 mm at 100 mm coordinates);
/// 1e-6 mm is far above that and four orders below the 0.01 mm gap bar. The STEP and IGES
/// writers declare the same value as the model's uncertainty, so CAD readers see the edges as shared.
pub const SEW_TOL_MM: f64 = 1e-6;

/// Largest difference of normalised knots (parameter range mapped to [0, 1]) and of normalised
/// weights (divided by the largest weight) between two boundary curves for them to count as the same
/// edge. Copies of one knot vector through an affine map differ by ~1e-16; 1e-9 is far above that and
/// far below any real difference between two knot layouts.
pub const SEW_PARAM_REL: f64 = 1e-9;

/// Smallest |signed volume| of a sewn shell relative to the cube of its bounding-box diagonal for its
/// orientation (outward or inward) to be trusted. A closed shell that encloses less is flat or
/// folded onto itself; the quadrature's round-off is ~1e-15 relative.
pub const SHELL_VOLUME_REL: f64 = 1e-9;

/// Floor of the clipped cotangent weights of the harmonic maps of jawcad-reverse's quad layout and
/// parametrisation (layout helper). Any positive floor makes every weight positive, so Tutte's and
/// Floater's theorems apply and the map onto a convex domain is one-to-one; 1e-3 is the weight of an
/// edge whose two opposite angles are about 89.97°, small against the weights of well-shaped
/// triangles (≈ 0.5–1) and large enough to keep the Laplacian far from singular.
pub const HARMONIC_WEIGHT_FLOOR: f64 = 1e-3;

/// Largest jump of a piecewise cubic at a break, relative to the largest absolute coefficient value
/// of its pieces (mm), for its exact conversion to a NURBS curve (nurbs helper,
/// `NurbsCurve::from_piecewise_cubic`): a B-spline of degree 3 with triple knots is continuous, so a
/// pp with a real jump cannot be converted. The fits of the crate (interpolation, csaps) are C² and
/// leave jumps of ~1e-15 relative round-off; 1e-9 is far above that and far below any real step.
pub const PP_CONTINUITY_REL: f64 = 1e-9;

/// Relative slack of the warm-start shortcut of the dental crate's nearest-neighbour tree
/// (`jawcad_dental::nn`): a query whose hint lies at squared distance `r²` is answered from the
/// hint's neighbour list only when `4 r² (1 + slack)` fits the list's squared radius, and the list
/// (whose squared distances are stored as `f32`, relative rounding 6e-8) is scanned up to that
/// reach. 1e-6 covers the `f32` rounding and the `f64` round-off of the triangle inequality
/// (~1e-15) with margin, and costs nothing measurable in reach.
pub const NN_WARM_SLACK_REL: f64 = 1e-6;

/// A point counts as *behind* a surface (penetrating it) only when the direction from it to its
/// closest point on the surface is within acos(0.9) ≈ 26° of that triangle's outward normal. Behind
/// an open scan's boundary, or beside a fold, the closest point lies on an edge at an oblique angle
/// and the point is not inside anything (dental occlusion certificates, `jawcad-dental`).
pub const BEHIND_SURFACE_COS: f64 = 0.9;

/// Twice the area of a planar triangle, relative to its longest edge squared, below which its
/// corners count as collinear in the dental base builder's planar constructions (ear clipping of
/// floors, straight runs along hull edges, folds of the relaxed blending strip, a section's u axis
/// parallel to its normal): about 10⁻⁹ rad of angle, far above the round-off of coordinates near
/// 100 mm (~10⁻¹⁴) and far below any real corner of a scan's outline (~10⁻³ rad).
pub const PLANAR_COLLINEAR_REL: f64 = 1e-9;
