//! Rigid registration of a point set (a scan's vertices) onto a target mesh: iterative closest
//! points, point-to-plane, trimmed, with several starts.
//!
//! Method. ICP (Besl & McKay 1992, "A method for registration of 3-D shapes", *IEEE PAMI* 14(2))
//! with the point-to-plane error of Chen & Medioni 1992 ("Object modelling by registration of
//! multiple range images", *Image Vis. Comput.* 10(3)), linearised as in Low 2004 ("Linear
//! least-squares optimization for point-to-plane ICP surface registration", UNC TR04-004): for a
//! source point `p` (current pose), its correspondence `q` (the nearest target vertex) and the
//! target's unit normal `n` at `q`, the residual `r = n·(p − q)` and the small motion
//! `p ↦ p + ω × (p − c) + t` about the current source centroid `c` give one row `[(p − c) × n, n]`
//! of a 6×6 normal system `JᵀJ x = −Jᵀr`, solved by Cholesky; the rotation update is the exact
//! rotation of the axis-angle vector `ω` (a unit quaternion, re-normalised after composing).
//!
//! - **Target normals**: angle-weighted vertex normals (Thürmer & Wüthrich 1998, "Computing vertex
//!   normals from polygonal facets", *J. Graphics Tools* 3(1)) of the target mesh. Vertices without a
//!   normal (unused, or used only by degenerate triangles) are left out of the target.
//! - **Correspondences**: the exact nearest target vertex ([`crate::nn::PointTree`], warm-started
//!   with the previous iteration's match) within `max_distance_mm`. A match comes with a
//!   certificate radius ([`crate::nn::PointTree::nearest_slot_certified`]); each update's motion of
//!   a point is bounded by `θ·ρ + |t|` (θ the update's rotation angle, ρ the point's distance to the
//!   source centroid, `t` its translation), and while the motion summed since the match stays below
//!   the radius the match is kept without a search (it is provably still the nearest vertex).
//! - **Trimming** (Chetverikov, Svirko, Stepanov & Krsek 2002, "The trimmed iterative closest point
//!   algorithm", *ICPR*): of the correspondences found, only the `trim_fraction` with the smallest
//!   point-to-point distances enter the system (ties at the cut-off all enter). Outliers and the part
//!   of a partial scan that has no counterpart do not pull the fit.
//! - **Stopping**: when the update moves the source centroid by less than `translation_tol_mm` and
//!   rotates by less than `rotation_tol_deg`, or after `max_iterations`; or a fixed number of
//!   iterations (benchmarks).
//! - **Several starts**: the initial pose; that pose turned by ± each angle about each principal axis
//!   of the source through its centroid; and the four proper principal-axis alignments of the source
//!   onto the target (centroid onto centroid). Each start runs a coarse ICP on a subsample of the
//!   source; the best by trimmed RMSE among the starts whose overlap reaches `min_overlap` (or, if
//!   none does, the one with the largest overlap) is refined on all points.
//!
//! **Determinism.** Source points are processed in fixed chunks of [`CHUNK`] points; every chunk
//! sums its part of the system, and the chunk sums are added in chunk order, so the result is
//! bitwise the same for every thread count.
//!
//! Frames: the source points and `init` are in the source's frame, the target in its own; the
//! returned transform maps source coordinates into target coordinates (mm).

use crate::nn::PointTree;
use crate::DentalError;
use jawcad_core::{Isometry3, Matrix3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::normals::angle_weighted_vertex_normals;
use jawcad_mesh::TriMesh;
use nalgebra::{Matrix6, Translation3, Vector6};
use rayon::prelude::*;
use serde::Serialize;

/// Source points per parallel chunk (fixed: the reduction order does not depend on threads).
pub const CHUNK: usize = 1024;
/// Fewest correspondences that a rigid update is computed from.
pub const MIN_CORRESPONDENCES: usize = 6;
/// Radius of the target tree's warm-start lists, in typical point spacings.
const WARM_RADIUS_SPACINGS: f64 = 2.5;
/// Largest radius of a warm-start list, in typical point spacings (where the sampling is coarse).
const WARM_MAX_RADIUS_SPACINGS: f64 = 7.5;
/// A warm-start list's radius in largest extents of its point's leaf box (a few local spacings).
const WARM_LEAF_FACTOR: f64 = 0.8;
/// No match.
const NONE: u32 = u32::MAX;

/// When ICP stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum IcpStop {
    /// Until an update moves the source centroid by less than `translation_tol_mm` and rotates by
    /// less than `rotation_tol_deg`, at most `max_iterations` updates.
    Converged {
        /// Most updates.
        max_iterations: usize,
        /// Translation of the centroid below which the fit has converged (mm).
        translation_tol_mm: f64,
        /// Rotation below which the fit has converged (degrees).
        rotation_tol_deg: f64,
    },
    /// Exactly this many updates (benchmarks; `converged` is then always false).
    FixedIterations {
        /// Number of updates.
        iterations: usize,
    },
}

impl Default for IcpStop {
    fn default() -> Self {
        IcpStop::Converged { max_iterations: 100, translation_tol_mm: 1e-6, rotation_tol_deg: 1e-6 }
    }
}

/// Which initial poses ICP tries.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum IcpStarts {
    /// Only the given initial pose.
    Single,
    /// Several starts (see the module documentation).
    Multi {
        /// Rotations (degrees) applied with both signs about each principal axis of the source.
        angles_deg: Vec<f64>,
        /// Whether the four principal-axis alignments of the source onto the target are tried.
        principal_alignment: bool,
        /// Updates of the coarse run of each start.
        coarse_iterations: usize,
        /// Source points (at most, an even subsample) of the coarse runs.
        coarse_points: usize,
    },
}

impl IcpStarts {
    /// ±15° and ±30° about each principal axis and the principal-axis alignments: 17 starts, each
    /// run coarsely for 20 updates on at most 4000 points.
    pub fn standard() -> Self {
        IcpStarts::Multi {
            angles_deg: vec![15.0, 30.0],
            principal_alignment: true,
            coarse_iterations: 20,
            coarse_points: 4000,
        }
    }
}

/// Options of [`icp`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IcpOptions {
    /// Largest distance of a correspondence (mm). Default 2.
    pub max_distance_mm: f64,
    /// Fraction of the correspondences (the closest ones) used in each update, in (0, 1].
    /// Default 0.9.
    pub trim_fraction: f64,
    /// When to stop.
    pub stop: IcpStop,
    /// Initial poses tried.
    pub starts: IcpStarts,
    /// Least overlap fraction (source points with a correspondence) for a start to win, in [0, 1].
    /// Default 0.
    pub min_overlap: f64,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions {
            max_distance_mm: 2.0,
            trim_fraction: 0.9,
            stop: IcpStop::default(),
            starts: IcpStarts::Single,
            min_overlap: 0.0,
        }
    }
}

/// How one start of a multi-start ICP did (its coarse run).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartScore {
    /// What the start is ("initial", "axis 0 +15°", "principal alignment 2").
    pub start: String,
    /// Trimmed point-to-plane RMSE after the coarse run (mm); NaN when it failed.
    pub rmse_mm: f64,
    /// Overlap fraction after the coarse run.
    pub overlap_fraction: f64,
    /// Whether its overlap reached `min_overlap`.
    pub admissible: bool,
    /// Why it failed, if it did.
    pub failure: Option<String>,
}

/// The result of [`icp`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IcpResult {
    /// Source coordinates → target coordinates.
    pub transform: Isometry3,
    /// The same transform as a row-major 4×4 matrix.
    pub transform_matrix: [[f64; 4]; 4],
    /// Point-to-plane RMSE over the kept (trimmed) correspondences at the final pose (mm).
    pub rmse_mm: f64,
    /// Point-to-point RMSE (to the nearest target vertex) over the same correspondences (mm).
    pub rmse_point_mm: f64,
    /// Fraction of the source points with a target vertex within `max_distance_mm` at the final pose.
    pub overlap_fraction: f64,
    /// Source points with a correspondence at the final pose.
    pub correspondences: usize,
    /// Correspondences kept after trimming at the final pose.
    pub kept: usize,
    /// Updates made (of the final, full run).
    pub iterations: usize,
    /// Whether the convergence test was met.
    pub converged: bool,
    /// Index in `starts` of the start that won (0 for a single start).
    pub start_index: usize,
    /// Every start's coarse result (empty for a single start).
    pub starts: Vec<StartScore>,
}

/// The target of ICP: its vertices in a nearest-neighbour tree and their normals, built once.
#[derive(Clone, Debug)]
pub struct IcpTarget {
    tree: PointTree,
    /// Unit normals and positions of the target points, in the tree's slot order.
    normals: Vec<Vector3>,
    slot_points: Vec<Point3>,
    centroid: Point3,
    axes: Matrix3,
}

impl IcpTarget {
    /// Builds the target from a mesh (its vertices with a normal).
    pub fn new(mesh: &TriMesh) -> Result<Self, DentalError> {
        let nrm = angle_weighted_vertex_normals(mesh);
        let mut pts = Vec::with_capacity(mesh.n_vertices());
        let mut normals = Vec::with_capacity(mesh.n_vertices());
        for (p, n) in mesh.positions().iter().zip(&nrm) {
            if n.norm_squared() > 0.0 {
                pts.push(*p);
                normals.push(*n);
            }
        }
        if pts.len() < MIN_CORRESPONDENCES {
            return Err(DentalError::BadInput {
                what: "ICP target".into(),
                reason: format!(
                    "{} vertices with a normal (non-degenerate triangles), at least {MIN_CORRESPONDENCES} needed",
                    pts.len()
                ),
            });
        }
        let (centroid, axes) = principal_axes(&pts);
        let mut tree = PointTree::new(&pts);
        // Warm lists of a few point spacings: late iterations move points by much less than that.
        let sp = tree.typical_spacing();
        tree.build_adaptive_warm_lists(
            WARM_RADIUS_SPACINGS * sp,
            WARM_MAX_RADIUS_SPACINGS * sp,
            WARM_LEAF_FACTOR,
        );
        let normals = tree.slot_ids().iter().map(|&i| normals[i as usize]).collect();
        let slot_points = tree.slot_ids().iter().map(|&i| pts[i as usize]).collect();
        Ok(IcpTarget { tree, normals, slot_points, centroid, axes })
    }

    /// The target's points (the vertices with a normal).
    pub fn points(&self) -> &[Point3] {
        self.tree.points()
    }

    /// The nearest-neighbour tree over [`Self::points`].
    pub fn tree(&self) -> &PointTree {
        &self.tree
    }
}

/// Registers `source` (points in the source frame) onto `target`, starting from `init`
/// (source → target). See the module documentation.
pub fn icp(
    target: &IcpTarget,
    source: &[Point3],
    init: &Isometry3,
    opts: &IcpOptions,
) -> Result<IcpResult, DentalError> {
    validate(source, opts)?;
    // Spatially ordered queries: consecutive points hit the same tree nodes (cache, branches) and
    // each point's neighbour is a good hint for the next.
    let sorted = morton_order(source);
    let source = &sorted[..];
    let mut scratch = Scratch::default();
    match &opts.starts {
        IcpStarts::Single => {
            let r = run(target, source, init, opts, &opts.stop, &mut scratch)?;
            Ok(r.into_result(0, Vec::new()))
        }
        IcpStarts::Multi { angles_deg, principal_alignment, coarse_iterations, coarse_points } => {
            let starts = start_poses(target, source, init, angles_deg, *principal_alignment);
            let stride = source.len().div_ceil((*coarse_points).max(1)).max(1);
            let sub: Vec<Point3> = source.iter().step_by(stride).copied().collect();
            let coarse_stop = IcpStop::Converged {
                max_iterations: *coarse_iterations,
                translation_tol_mm: 1e-4,
                rotation_tol_deg: 1e-4,
            };
            let mut scores = Vec::with_capacity(starts.len());
            let mut poses = Vec::with_capacity(starts.len());
            let mut first_err = None;
            for (name, pose) in &starts {
                match run(target, &sub, pose, opts, &coarse_stop, &mut scratch) {
                    Ok(r) => {
                        scores.push(StartScore {
                            start: name.clone(),
                            rmse_mm: r.rmse_mm,
                            overlap_fraction: r.overlap,
                            admissible: r.overlap >= opts.min_overlap,
                            failure: None,
                        });
                        poses.push(Some(r.iso));
                    }
                    Err(e) => {
                        scores.push(StartScore {
                            start: name.clone(),
                            rmse_mm: f64::NAN,
                            overlap_fraction: 0.0,
                            admissible: false,
                            failure: Some(e.to_string()),
                        });
                        poses.push(None);
                        first_err.get_or_insert(e);
                    }
                }
            }
            let best = pick_best(&scores, &poses);
            let Some(best) = best else {
                return Err(first_err.unwrap_or(DentalError::TooFewCorrespondences {
                    found: 0,
                    needed: MIN_CORRESPONDENCES,
                    max_distance_mm: opts.max_distance_mm,
                    iteration: 0,
                }));
            };
            let pose = poses[best].unwrap_or(*init);
            let r = run(target, source, &pose, opts, &opts.stop, &mut scratch)?;
            Ok(r.into_result(best, scores))
        }
    }
}

/// The points sorted along a Morton (Z-order) curve of their bounding box (10 bits per axis; ties
/// by index, so the order is deterministic).
fn morton_order(pts: &[Point3]) -> Vec<Point3> {
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in pts {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let ext = hi - lo;
    let scale = |d: usize| if ext[d] > 0.0 { 1023.0 / ext[d] } else { 0.0 };
    let sc = [scale(0), scale(1), scale(2)];
    let spread = |v: u64| {
        // Bits of a 10-bit value spread to every third bit.
        let mut x = v & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let mut keys: Vec<u64> = pts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = |d: usize| (((p[d] - lo[d]) * sc[d]) as u64).min(1023);
            let code = spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2);
            (code << 32) | i as u64
        })
        .collect();
    // Unique keys (the index is in the low bits): the parallel sort is deterministic.
    keys.par_sort_unstable();
    keys.iter().map(|k| pts[(k & 0xffff_ffff) as usize]).collect()
}

/// The admissible start with the lowest RMSE (ties: the first), else the start with the largest
/// overlap; `None` when every start failed.
fn pick_best(scores: &[StartScore], poses: &[Option<Isometry3>]) -> Option<usize> {
    let ok = |i: &usize| poses[*i].is_some() && scores[*i].rmse_mm.is_finite();
    let adm = (0..scores.len())
        .filter(ok)
        .filter(|&i| scores[i].admissible)
        .min_by(|&a, &b| scores[a].rmse_mm.total_cmp(&scores[b].rmse_mm).then(a.cmp(&b)));
    adm.or_else(|| {
        (0..scores.len()).filter(ok).min_by(|&a, &b| {
            scores[b].overlap_fraction.total_cmp(&scores[a].overlap_fraction).then(a.cmp(&b))
        })
    })
}

fn validate(source: &[Point3], opts: &IcpOptions) -> Result<(), DentalError> {
    if source.len() < MIN_CORRESPONDENCES {
        return Err(DentalError::BadInput {
            what: "ICP source".into(),
            reason: format!("{} points, at least {MIN_CORRESPONDENCES} needed", source.len()),
        });
    }
    if let Some(i) = source.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())) {
        return Err(DentalError::BadInput {
            what: "ICP source".into(),
            reason: format!("point {i} is not finite"),
        });
    }
    let bad = |name, value: f64, reason: &str| {
        Err(DentalError::BadOption { name, value, reason: reason.to_string() })
    };
    if !(opts.max_distance_mm > 0.0 && opts.max_distance_mm.is_finite()) {
        return bad("IcpOptions::max_distance_mm", opts.max_distance_mm, "a positive, finite distance (mm)");
    }
    if !(opts.trim_fraction > 0.0 && opts.trim_fraction <= 1.0) {
        return bad("IcpOptions::trim_fraction", opts.trim_fraction, "in (0, 1]");
    }
    if !(0.0..=1.0).contains(&opts.min_overlap) {
        return bad("IcpOptions::min_overlap", opts.min_overlap, "in [0, 1]");
    }
    if let IcpStop::Converged { translation_tol_mm, rotation_tol_deg, .. } = opts.stop {
        if !(translation_tol_mm >= 0.0 && translation_tol_mm.is_finite()) {
            return bad(
                "IcpStop::Converged::translation_tol_mm",
                translation_tol_mm,
                "non-negative, finite (mm)",
            );
        }
        if !(rotation_tol_deg >= 0.0 && rotation_tol_deg.is_finite()) {
            return bad(
                "IcpStop::Converged::rotation_tol_deg",
                rotation_tol_deg,
                "non-negative, finite (degrees)",
            );
        }
    }
    if let IcpStarts::Multi { angles_deg, .. } = &opts.starts {
        if let Some(&a) = angles_deg.iter().find(|a| !a.is_finite()) {
            return bad("IcpStarts::Multi::angles_deg", a, "finite angles (degrees)");
        }
    }
    Ok(())
}

/// The named start poses of a multi-start run.
fn start_poses(
    target: &IcpTarget,
    source: &[Point3],
    init: &Isometry3,
    angles_deg: &[f64],
    principal_alignment: bool,
) -> Vec<(String, Isometry3)> {
    let mut out = vec![("initial".to_string(), *init)];
    let (cs, vs) = principal_axes(source);
    let c = init * cs;
    let axes = init.rotation.to_rotation_matrix().into_inner() * vs;
    for &a in angles_deg {
        for k in 0..3 {
            for s in [1.0, -1.0] {
                let axis = nalgebra::Unit::new_normalize(axes.column(k).into_owned());
                let rot = UnitQuaternion::from_axis_angle(&axis, s * a.to_radians());
                let about_c = Isometry3::from_parts(Translation3::from(c.coords - rot * c.coords), rot);
                out.push((format!("axis {k} {:+}°", s * a), about_c * init));
            }
        }
    }
    if principal_alignment {
        let signs = [[1.0, 1.0, 1.0], [-1.0, -1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, -1.0]];
        for (k, s) in signs.iter().enumerate() {
            let sm = Matrix3::from_diagonal(&Vector3::new(s[0], s[1], s[2]));
            let r = target.axes * sm * vs.transpose();
            let rot = UnitQuaternion::from_matrix(&r);
            let t = target.centroid.coords - rot * cs.coords;
            out.push((format!("principal alignment {k}"), Isometry3::from_parts(Translation3::from(t), rot)));
        }
    }
    out
}

/// Centroid and principal axes (columns, decreasing variance, right-handed, each with its largest
/// component positive) of a point set.
fn principal_axes(pts: &[Point3]) -> (Point3, Matrix3) {
    let n = pts.len().max(1) as f64;
    let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in pts {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]).then(a.cmp(&b)));
    let mut axes = Matrix3::zeros();
    for (k, &i) in idx.iter().enumerate() {
        let mut v = eig.eigenvectors.column(i).into_owned();
        let m = v.iamax();
        if v[m] < 0.0 {
            v = -v;
        }
        axes.set_column(k, &v);
    }
    if axes.determinant() < 0.0 {
        let v = -axes.column(2).into_owned();
        axes.set_column(2, &v);
    }
    (Point3::from(c), axes)
}

/// Per-chunk sums of the point-to-plane system.
#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    /// Upper triangle of JᵀJ, row-major.
    ata: [f64; 21],
    atb: [f64; 6],
    sum_r2: f64,
    sum_d2: f64,
    kept: usize,
    matched: usize,
}

impl Acc {
    #[inline(always)]
    fn add(&mut self, a: &Vector3, n: &Vector3, r: f64, d2: f64) {
        let c = a.cross(n);
        let j = [c.x, c.y, c.z, n.x, n.y, n.z];
        let mut k = 0;
        for i in 0..6 {
            for jj in i..6 {
                self.ata[k] += j[i] * j[jj];
                k += 1;
            }
            self.atb[i] += j[i] * r;
        }
        self.sum_r2 += r * r;
        self.sum_d2 += d2;
        self.kept += 1;
    }

    fn merge(&mut self, o: &Acc) {
        for k in 0..21 {
            self.ata[k] += o.ata[k];
        }
        for k in 0..6 {
            self.atb[k] += o.atb[k];
        }
        self.sum_r2 += o.sum_r2;
        self.sum_d2 += o.sum_d2;
        self.kept += o.kept;
        self.matched += o.matched;
    }
}

/// Reusable buffers of a run.
#[derive(Default)]
struct Scratch {
    hints: Vec<u32>,
    /// Per source point: how far (mm) it may still move with its match certainly unchanged.
    budget: Vec<f64>,
    /// Per source point: its distance from the source centroid (mm; invariant under the pose).
    rad: Vec<f64>,
    /// The last update's rotation angle (rad) and translation length (mm): a point at distance ρ
    /// from the centre moved by at most angle · ρ + translation.
    step: (f64, f64),
    d2: Vec<f64>,
    sel: Vec<f64>,
    accs: Vec<Acc>,
}

/// The outcome of one run.
struct RunOut {
    iso: Isometry3,
    rmse_mm: f64,
    rmse_point_mm: f64,
    overlap: f64,
    matched: usize,
    kept: usize,
    iterations: usize,
    converged: bool,
}

impl RunOut {
    fn into_result(self, start_index: usize, starts: Vec<StartScore>) -> IcpResult {
        let rows = jawcad_core::isometry_to_rows(&self.iso);
        IcpResult {
            transform: self.iso,
            transform_matrix: rows,
            rmse_mm: self.rmse_mm,
            rmse_point_mm: self.rmse_point_mm,
            overlap_fraction: self.overlap,
            correspondences: self.matched,
            kept: self.kept,
            iterations: self.iterations,
            converged: self.converged,
            start_index,
            starts,
        }
    }
}

/// One ICP run from `init` with the given stopping rule.
fn run(
    target: &IcpTarget,
    src: &[Point3],
    init: &Isometry3,
    opts: &IcpOptions,
    stop: &IcpStop,
    s: &mut Scratch,
) -> Result<RunOut, DentalError> {
    let n = src.len();
    s.hints.clear();
    s.hints.resize(n, NONE);
    s.d2.clear();
    s.d2.resize(n, f64::INFINITY);
    s.budget.clear();
    s.budget.resize(n, 0.0);
    s.accs.clear();
    s.accs.resize(n.div_ceil(CHUNK), Acc::default());
    let c0 = src.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    s.rad.clear();
    s.rad.extend(src.iter().map(|p| (p.coords - c0).norm()));
    s.step = (0.0, 0.0);
    let max_d2 = opts.max_distance_mm * opts.max_distance_mm;
    let (max_it, tol_t, tol_r) = match *stop {
        IcpStop::Converged { max_iterations, translation_tol_mm, rotation_tol_deg } => {
            (max_iterations, translation_tol_mm, rotation_tol_deg.to_radians())
        }
        IcpStop::FixedIterations { iterations } => (iterations, -1.0, -1.0),
    };
    let mut iso = *init;
    let mut iterations = 0;
    let mut converged = false;
    loop {
        let c = iso * Point3::from(c0);
        let acc = system(target, src, &iso, &c, max_d2, opts.trim_fraction, s);
        if iterations == max_it || converged {
            let kept = acc.kept.max(1) as f64;
            return Ok(RunOut {
                iso,
                rmse_mm: (acc.sum_r2 / kept).sqrt(),
                rmse_point_mm: (acc.sum_d2 / kept).sqrt(),
                overlap: acc.matched as f64 / n as f64,
                matched: acc.matched,
                kept: acc.kept,
                iterations,
                converged,
            });
        }
        if acc.kept < MIN_CORRESPONDENCES {
            return Err(DentalError::TooFewCorrespondences {
                found: acc.kept,
                needed: MIN_CORRESPONDENCES,
                max_distance_mm: opts.max_distance_mm,
                iteration: iterations,
            });
        }
        let mut a = Matrix6::zeros();
        let mut k = 0;
        for i in 0..6 {
            for j in i..6 {
                a[(i, j)] = acc.ata[k];
                a[(j, i)] = acc.ata[k];
                k += 1;
            }
        }
        let b = Vector6::from_column_slice(&acc.atb);
        let Some(ch) = a.cholesky() else {
            return Err(DentalError::SingularIcp { iteration: iterations });
        };
        let x = -ch.solve(&b);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(DentalError::SingularIcp { iteration: iterations });
        }
        let w = Vector3::new(x[0], x[1], x[2]);
        let t = Vector3::new(x[3], x[4], x[5]);
        let rot = UnitQuaternion::from_scaled_axis(w);
        let inc = Isometry3::from_parts(Translation3::from(c.coords + t - rot * c.coords), rot);
        iso = inc * iso;
        iso.rotation.renormalize();
        s.step = (rot.angle(), t.norm());
        iterations += 1;
        if t.norm() < tol_t && w.norm() < tol_r {
            converged = true;
        }
    }
}

/// Matches every source point at pose `iso` (hints updated) and sums the point-to-plane system over
/// the kept correspondences.
fn system(
    target: &IcpTarget,
    src: &[Point3],
    iso: &Isometry3,
    c: &Point3,
    max_d2: f64,
    trim: f64,
    s: &mut Scratch,
) -> Acc {
    let rot = iso.rotation.to_rotation_matrix().into_inner();
    let tr = iso.translation.vector;
    let tree = &target.tree;
    let normals = &target.normals;
    let tpts = &target.slot_points;
    let fused = trim >= 1.0;
    // Motion bound of a point at distance ρ from the centre since the last pass, with slack for
    // the rounding of the poses (relative, and absolute per update).
    let (ang, tlen) = (s.step.0 * (1.0 + 1e-9), s.step.1 * (1.0 + 1e-9) + 1e-9);
    src.par_chunks(CHUNK)
        .zip(s.hints.par_chunks_mut(CHUNK))
        .zip(s.d2.par_chunks_mut(CHUNK))
        .zip(s.budget.par_chunks_mut(CHUNK))
        .zip(s.rad.par_chunks(CHUNK))
        .zip(s.accs.par_iter_mut())
        .for_each(|(((((ps, hs), ds), bs), rs), acc)| {
            let mut a = Acc::default();
            let mut prev = NONE;
            for ((((p0, h), d), bu), &rad) in
                ps.iter().zip(hs.iter_mut()).zip(ds.iter_mut()).zip(bs.iter_mut()).zip(rs)
            {
                let p = Point3::from(rot * p0.coords + tr);
                let moved = ang * rad + tlen;
                let found = if *h != NONE && *bu > moved {
                    // Certified: the nearest point is still the previous match.
                    *bu -= moved;
                    let q = *h;
                    let v = p - tpts[q as usize];
                    // Summed as the tree sums it (x, y, z), so the value is the same bit for bit.
                    let d2 = v.x * v.x + v.y * v.y + v.z * v.z;
                    (d2 <= max_d2).then_some((q, d2))
                } else {
                    // Without a match of its own yet, the previous point's match is the hint.
                    let hint = if *h != NONE { *h } else { prev };
                    match tree.nearest_slot_certified(&p, max_d2, hint) {
                        Some((q, d2, g)) => {
                            *h = q;
                            *bu = g;
                            Some((q, d2))
                        }
                        None => {
                            *bu = 0.0;
                            None
                        }
                    }
                };
                match found {
                    Some((q, d2)) => {
                        prev = q;
                        *d = d2;
                        a.matched += 1;
                        if fused {
                            let nq = &normals[q as usize];
                            let r = nq.dot(&(p - tpts[q as usize]));
                            a.add(&(p - c), nq, r, d2);
                        }
                    }
                    None => *d = f64::INFINITY,
                }
            }
            *acc = a;
        });
    if !fused {
        let matched: usize = s.accs.iter().map(|a| a.matched).sum();
        let thr = if matched == 0 {
            max_d2
        } else {
            s.sel.clear();
            s.sel.extend(s.d2.iter().copied().filter(|d| d.is_finite()));
            let k = ((trim * matched as f64).ceil() as usize).clamp(1, matched) - 1;
            let (_, v, _) = s.sel.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
            *v
        };
        src.par_chunks(CHUNK)
            .zip(s.hints.par_chunks(CHUNK))
            .zip(s.d2.par_chunks(CHUNK))
            .zip(s.accs.par_iter_mut())
            .for_each(|(((ps, hs), ds), acc)| {
                let mut a = Acc { matched: acc.matched, ..Acc::default() };
                for ((p0, &q), &d2) in ps.iter().zip(hs).zip(ds) {
                    if d2 <= thr {
                        let p = Point3::from(rot * p0.coords + tr);
                        let nq = &normals[q as usize];
                        let r = nq.dot(&(p - tpts[q as usize]));
                        a.add(&(p - c), nq, r, d2);
                    }
                }
                *acc = a;
            });
    }
    let mut total = Acc::default();
    for a in &s.accs {
        total.merge(a);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_mesh::primitives::icosphere;

    #[test]
    fn certified_matches_equal_brute_force_after_every_run_length() {
        // Target and source of different samplings (ties and irregular spacing on the icosphere).
        let target = icosphere(Point3::origin(), 5.0, 4);
        let t = IcpTarget::new(&target).unwrap();
        let src: Vec<Point3> = icosphere(Point3::new(0.2, -0.1, 0.15), 5.05, 3)
            .positions()
            .iter()
            .map(|p| {
                let r = UnitQuaternion::from_euler_angles(0.03, -0.02, 0.05);
                r * p
            })
            .collect();
        let opts = IcpOptions { trim_fraction: 1.0, ..IcpOptions::default() };
        let max_d2 = opts.max_distance_mm * opts.max_distance_mm;
        let mut s = Scratch::default();
        for its in [0, 1, 2, 5, 12] {
            let stop = IcpStop::FixedIterations { iterations: its };
            let r = run(&t, &src, &Isometry3::identity(), &opts, &stop, &mut s).unwrap();
            // The pose applied as `system` applies it (rotation matrix, then translation).
            let rot = r.iso.rotation.to_rotation_matrix().into_inner();
            for (k, p0) in src.iter().enumerate() {
                let p = Point3::from(rot * p0.coords + r.iso.translation.vector);
                let mut best: Option<(u32, f64)> = None;
                for (i, q) in t.points().iter().enumerate() {
                    let v = p - q;
                    let d2 = v.x * v.x + v.y * v.y + v.z * v.z;
                    if d2 <= max_d2 && best.is_none_or(|(_, b)| d2 < b) {
                        best = Some((i as u32, d2));
                    }
                }
                let got = (s.d2[k].is_finite()).then(|| (t.tree.slot_ids()[s.hints[k] as usize], s.d2[k]));
                assert_eq!(got, best, "{its} iterations, point {k}");
            }
            // The later passes did take the certified path (points with a budget left).
            let with_budget = s.budget.iter().filter(|&&b| b > 0.0).count();
            if its >= 5 {
                // Measured: 189 of 642 after 5 iterations.
                assert!(with_budget * 5 > src.len(), "{with_budget} of {}", src.len());
            }
        }
    }

    #[test]
    fn options_are_checked() {
        let m = icosphere(Point3::origin(), 5.0, 2);
        let t = IcpTarget::new(&m).unwrap();
        let src = m.positions().to_vec();
        let o = IcpOptions { trim_fraction: 0.0, ..IcpOptions::default() };
        assert!(matches!(icp(&t, &src, &Isometry3::identity(), &o), Err(DentalError::BadOption { .. })));
        let o = IcpOptions { max_distance_mm: -1.0, ..IcpOptions::default() };
        assert!(matches!(icp(&t, &src, &Isometry3::identity(), &o), Err(DentalError::BadOption { .. })));
        let r = icp(&t, &src[..3], &Isometry3::identity(), &IcpOptions::default());
        assert!(matches!(r, Err(DentalError::BadInput { .. })));
        // Far away: no correspondence at all.
        let far = Isometry3::translation(100.0, 0.0, 0.0);
        let r = icp(&t, &src, &far, &IcpOptions::default());
        assert!(matches!(r, Err(DentalError::TooFewCorrespondences { found: 0, .. })));
    }
}
