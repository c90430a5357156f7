//! Global least-squares fit of a G1 network of B-spline patches to a parametrised quad layout.
//!
//! One tensor-product B-spline patch of degree `p` (default 5, the paper's degree) with `k × k`
//! uniform spans per quad. Neighbouring patches share their boundary control points, so the network
//! is watertight by construction (gap 0 up to rounding). All control points are found together by
//! minimising
//!
//! ```text
//!   Σ_d |S_q(d)(u_d, v_d) − x_d|²                     data: mesh vertices and triangle centroids
//! + λ Σ_q n_q ∫∫ |S_uu|² + 2|S_uv|² + |S_vv|² du dv    thin-plate fairness (Piegl & Tiller 9.4)
//! + μ Σ_edges Σ_t |D_A(t) + D_B(t) − γ(t) T(t)|²       G1 across every layout edge
//! ```
//!
//! The G1 term is the linear G1 condition of Peters (*Smooth free-form surfaces over irregular
//! meshes generalizing quadratic splines*, CAGD 10, 1993; the same scheme as in Loop & Schaefer,
//! *Approximating Catmull–Clark subdivision surfaces with bicubic patches*, TOG 2008): along an edge
//! from a layout vertex of valence `n` (t = 0) to one of valence `m` (t = 1), with `T` the edge's
//! tangent and `D_A`, `D_B` the derivatives of the two patches across it (pointing into each
//! patch), `D_A + D_B = γ T` with `γ(t) = 2 cos(2π/n)(1 − t) − 2 cos(2π/m) t`. Where it holds, both
//! patches' tangent planes contain `T` and `D_A`, hence coincide: G1. It is `C1` (γ = 0) between
//! regular vertices, and at a vertex of any valence it asks for the corner tangents to be an
//! affine image of a regular star, which is what lets every valence be joined. The condition is
//! linear in the control points and the same for x, y and z, so each pass is one sparse SPD
//! factorization with three right-hand sides; it is imposed by a penalty at samples along every
//! edge, ends included, and the quality report measures what remains (the normal angle).
//!
//! Between passes every data point's parameters are corrected by Newton projection onto its patch
//! (Hoschek's parameter correction). The linear systems are solved by faer's sparse Cholesky,
//! sequentially, so the result is the same bytes whatever the thread count; assembly runs in
//! parallel and is summed in a fixed order.

use crate::network::{side_uv, QuadLayout, QuadParam};
use crate::ReverseError;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use jawcad_core::{Point3, Vector3};
use jawcad_spline::nurbs::basis::{basis_derivatives, find_span};
use jawcad_spline::nurbs::fair::thin_plate_energy;
use jawcad_spline::NurbsSurface;
use rayon::prelude::*;

/// Options of the network fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitOptions {
    /// Degree in u and v (the paper: 5).
    pub degree: usize,
    /// Uniform knot spans per patch side (1: one Bézier patch per quad).
    pub spans: usize,
    /// Fairness weight λ (dimensionless: relative to each patch's mean squared residual).
    pub fairness: f64,
    /// G1 weight μ (dimensionless: relative to the data term of one patch).
    pub g1_weight: f64,
    /// G1 samples per knot span along each edge (plus one).
    pub g1_samples_per_span: usize,
    /// Fit passes, each after a parameter correction of the previous one's data.
    pub passes: usize,
    /// Newton steps of parameter correction per data point between passes.
    pub newton_steps: usize,
    /// How the G1 condition's coefficients are chosen.
    pub g1: G1Scheme,
}

/// The coefficients of the linear G1 condition `a D_A + D_B = b T` across each edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum G1Scheme {
    /// Peters' fixed coefficients (`a = 1`, `b` linear from the end valences): the corner tangents
    /// must be an affine image of a regular star; robust, but it bends the surface where the
    /// layout's corner angles are far from regular.
    Peters,
    /// Coefficients read off the previous pass (the first pass is unconstrained), so any corner
    /// configuration the data have is kept (default).
    Adaptive,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            degree: 5,
            spans: 1,
            fairness: 1e-5,
            g1_weight: 1e4,
            g1_samples_per_span: 10,
            passes: 4,
            newton_steps: 4,
            g1: G1Scheme::Adaptive,
        }
    }
}

/// The fitted network: one patch per quad of the layout, in quad order.
#[derive(Debug, Clone)]
pub struct PatchNetwork {
    /// Patches, `patches[q]` for quad `q`, parameter domain `[0, 1]²` with the layout's corner
    /// convention (outward normal `S_u × S_v`).
    pub patches: Vec<NurbsSurface>,
    /// Final parameters of the data points: per quad, `(point, [u, v])`.
    pub data: Vec<Vec<(Point3, [f64; 2])>>,
}

/// Figures of the fit passes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// Degree in u and v.
    pub degree: usize,
    /// Knot spans per patch side.
    pub spans: usize,
    /// Control points (unknown positions) of the network.
    pub control_points: usize,
    /// Data points (mesh vertices per quad that holds them, and triangle centroids).
    pub data_points: usize,
    /// G1 sample conditions per pass.
    pub g1_samples: usize,
    /// RMS residual of the data after each pass (mm), after its parameter correction.
    pub pass_rms_mm: Vec<f64>,
    /// Largest residual after each pass (mm).
    pub pass_max_mm: Vec<f64>,
    /// Wall time (s).
    pub seconds: f64,
}

/// Control-point numbering of the network: layout vertices, then edge interiors (in edge order and
/// edge direction), then patch interiors.
struct Numbering {
    /// Control points per side.
    n: usize,
    /// For each quad, the global id of control point `(i, j)` at `i * n + j`.
    ids: Vec<Vec<u32>>,
    total: usize,
}

fn numbering(layout: &QuadLayout, n: usize) -> Numbering {
    let nv = layout.corners.len();
    let ne = layout.edges.len();
    let inner = n - 2;
    let edge_base = nv;
    let face_base = nv + ne * inner;
    let mut ids = Vec::with_capacity(layout.quads.len());
    for (q, quad) in layout.quads.iter().enumerate() {
        let mut id = vec![0u32; n * n];
        let c = quad.corners;
        id[0] = c[0];
        id[(n - 1) * n] = c[1];
        id[(n - 1) * n + n - 1] = c[2];
        id[n - 1] = c[3];
        // Position s (1..n-1) along side k from corner k, to (i, j).
        let at = |k: usize, s: usize| -> (usize, usize) {
            match k {
                0 => (s, 0),
                1 => (n - 1, s),
                2 => (n - 1 - s, n - 1),
                _ => (0, n - 1 - s),
            }
        };
        for (k, &(e, rev)) in quad.sides.iter().enumerate() {
            for s in 1..n - 1 {
                let t = if rev { n - 2 - s } else { s - 1 };
                let (i, j) = at(k, s);
                id[i * n + j] = (edge_base + e as usize * inner + t) as u32;
            }
        }
        let fb = face_base + q * inner * inner;
        for i in 1..n - 1 {
            for j in 1..n - 1 {
                id[i * n + j] = (fb + (i - 1) * inner + (j - 1)) as u32;
            }
        }
        ids.push(id);
    }
    Numbering { n, ids, total: face_base + layout.quads.len() * inner * inner }
}

/// Uniform clamped knots of `spans` spans and degree `p` on `[0, 1]`.
fn uniform_knots(p: usize, spans: usize) -> Vec<f64> {
    let mut k = vec![0.0; p + 1];
    for s in 1..spans {
        k.push(s as f64 / spans as f64);
    }
    k.extend(std::iter::repeat_n(1.0, p + 1));
    k
}

/// Basis values of one patch at `(u, v)`: the first control index (i0, j0) of the non-zero block
/// and the tensor values and first derivatives `(N, N_u, N_v)` over the `(p+1)²` block.
struct LocalBasis {
    i0: usize,
    j0: usize,
    w: usize,
    val: [f64; 36],
    du: [f64; 36],
    dv: [f64; 36],
}

fn local_basis(knots: &[f64], p: usize, count: usize, u: f64, v: f64) -> LocalBasis {
    let w = p + 1;
    let su = find_span(knots, p, count, u);
    let sv = find_span(knots, p, count, v);
    let mut bu = [0.0f64; 2 * 16];
    let mut bv = [0.0f64; 2 * 16];
    basis_derivatives(knots, p, su, u, 1, &mut bu);
    basis_derivatives(knots, p, sv, v, 1, &mut bv);
    let mut lb = LocalBasis { i0: su - p, j0: sv - p, w, val: [0.0; 36], du: [0.0; 36], dv: [0.0; 36] };
    for a in 0..w {
        for b in 0..w {
            lb.val[a * w + b] = bu[a] * bv[b];
            lb.du[a * w + b] = bu[w + a] * bv[b];
            lb.dv[a * w + b] = bu[a] * bv[w + b];
        }
    }
    lb
}

/// Fits the network. `param` gives the initial parameters; the mesh of the layout supplies the
/// data (its vertices and triangle centroids).
pub fn fit_network(
    layout: &QuadLayout,
    param: &QuadParam,
    opts: &FitOptions,
) -> Result<(PatchNetwork, FitReport), ReverseError> {
    let t0 = std::time::Instant::now();
    let p = opts.degree;
    if !(1..=5).contains(&p) {
        return Err(ReverseError::Fit(format!("degree {p} is outside 1..=5")));
    }
    if opts.spans == 0 || opts.spans > 8 {
        return Err(ReverseError::Fit(format!("{} spans per side is outside 1..=8", opts.spans)));
    }
    if param.quads.len() != layout.quads.len() {
        return Err(ReverseError::Fit(format!(
            "{} parametrised quads for a layout of {}",
            param.quads.len(),
            layout.quads.len()
        )));
    }
    let nq = layout.quads.len();
    let count = p + opts.spans;
    let knots = uniform_knots(p, opts.spans);
    let num = numbering(layout, count);
    let pos = layout.mesh.positions();

    // Data points per quad: the vertices of its region and the centroids of its triangles.
    let mut data: Vec<Vec<(Point3, [f64; 2])>> =
        param.quads.iter().map(|l| l.iter().map(|&(v, uv)| (pos[v as usize], uv)).collect()).collect();
    {
        let mut lookup: Vec<std::collections::HashMap<u32, [f64; 2]>> = Vec::with_capacity(nq);
        for l in &param.quads {
            lookup.push(l.iter().map(|&(v, uv)| (v, uv)).collect());
        }
        for (t, tri) in layout.mesh.triangles().iter().enumerate() {
            let q = layout.face_quad[t] as usize;
            let m = &lookup[q];
            let mut uv = [0.0; 2];
            let mut c = Vector3::zeros();
            for &v in tri {
                let Some(x) = m.get(&v) else {
                    return Err(ReverseError::Fit(format!(
                        "vertex {v} of triangle {t} has no parameters in quad {q}"
                    )));
                };
                uv[0] += x[0] / 3.0;
                uv[1] += x[1] / 3.0;
                c += pos[v as usize].coords / 3.0;
            }
            data[q].push((Point3::from(c), uv));
        }
    }
    let n_data: usize = data.iter().map(Vec::len).sum();

    let energy = thin_plate_energy(&knots, p, &knots, p);
    if energy.len() != count * count * count * count {
        return Err(ReverseError::Fit("the fairness matrix could not be made for these knots".into()));
    }
    let mut control;
    let mut report = FitReport {
        degree: p,
        spans: opts.spans,
        control_points: num.total,
        data_points: n_data,
        g1_samples: 0,
        pass_rms_mm: Vec::new(),
        pass_max_mm: Vec::new(),
        seconds: 0.0,
    };
    let per_edge = opts.g1_samples_per_span * opts.spans;
    let holders = edge_holders(layout)?;
    let peters = peters_coefs(layout, per_edge);
    let mut g1 = g1_rows(&holders, &num, &knots, p, &peters);
    report.g1_samples = g1.len();
    let mut patches: Vec<NurbsSurface> = Vec::new();
    let mean_data = n_data as f64 / nq.max(1) as f64;
    let samples_per_edge = (opts.g1_samples_per_span * opts.spans + 1) as f64;
    let mu = opts.g1_weight * mean_data / samples_per_edge;
    for pass in 0..opts.passes.max(1) {
        // Adaptive G1: an unconstrained first pass, then coefficients read off the last fit.
        let mu_pass = if opts.g1 == G1Scheme::Adaptive && pass == 0 { 0.0 } else { mu };
        control = solve_pass(&num, &knots, p, &data, &g1, &energy, opts.fairness, mu_pass)?;
        patches = build_patches(&num, &knots, p, &control)?;
        // Parameter correction, then the residuals.
        let (rms, max) = correct_parameters(&patches, &mut data, opts.newton_steps);
        report.pass_rms_mm.push(rms);
        report.pass_max_mm.push(max);
        if opts.g1 == G1Scheme::Adaptive {
            let coefs = adaptive_coefs(layout, &holders, &patches, &peters, per_edge);
            g1 = g1_rows(&holders, &num, &knots, p, &coefs);
        }
    }
    report.seconds = t0.elapsed().as_secs_f64();
    Ok((PatchNetwork { patches, data }, report))
}

/// A G1 condition row: coefficients over global control ids (the same for x, y and z).
type Row = Vec<(u32, f64)>;

/// The two quads of a layout edge: `(quad, side, reversed)` each.
type Holders = [(usize, usize, bool); 2];

/// Which quads hold each layout edge, exactly two per edge.
fn edge_holders(layout: &QuadLayout) -> Result<Vec<Holders>, ReverseError> {
    let mut holders: Vec<Vec<(usize, usize, bool)>> = vec![Vec::new(); layout.edges.len()];
    for (q, quad) in layout.quads.iter().enumerate() {
        for (k, &(e, rev)) in quad.sides.iter().enumerate() {
            holders[e as usize].push((q, k, rev));
        }
    }
    holders
        .into_iter()
        .enumerate()
        .map(|(e, h)| match h[..] {
            [a, b] => Ok([a, b]),
            _ => Err(ReverseError::Fit(format!("layout edge {e} is a side of {} quads, not 2", h.len()))),
        })
        .collect()
}

/// For side `k` of a quad (network.rs): the derivative across the side into the patch and the
/// derivative along it (d/ds), as coefficients of `(S_u, S_v)`: side 0 `(s, 0)`: D = S_v,
/// dC/ds = S_u; side 1 `(1, s)`: D = −S_u, dC/ds = S_v; side 2 `(1 − s, 1)`: D = −S_v,
/// dC/ds = −S_u; side 3 `(0, 1 − s)`: D = S_u, dC/ds = −S_v. With `s = 1 − t` on a side that runs
/// against its edge, dC/dt = −dC/ds.
fn side_derivatives(k: usize) -> (f64, f64, f64, f64) {
    match k {
        0 => (0.0, 1.0, 1.0, 0.0),
        1 => (-1.0, 0.0, 0.0, 1.0),
        2 => (0.0, -1.0, -1.0, 0.0),
        _ => (1.0, 0.0, 0.0, -1.0),
    }
}

/// The G1 coefficients at every sample of every edge: the condition is
/// `a · D_A(t) + D_B(t) − b · T(t) = 0` (A, B the edge's first and second quad).
type Coefs = Vec<Vec<(f64, f64)>>;

/// Peters' coefficients: `a = 1`, `b = γ(t) = 2 cos(2π/n)(1 − t) − 2 cos(2π/m) t`.
fn peters_coefs(layout: &QuadLayout, per_edge: usize) -> Coefs {
    let mut valence = vec![0usize; layout.corners.len()];
    for quad in &layout.quads {
        for &c in &quad.corners {
            valence[c as usize] += 1;
        }
    }
    layout
        .edges
        .iter()
        .map(|e| {
            let ca = (2.0 * std::f64::consts::PI / valence[e.ends[0] as usize].max(3) as f64).cos();
            let cb = (2.0 * std::f64::consts::PI / valence[e.ends[1] as usize].max(3) as f64).cos();
            (0..=per_edge)
                .map(|s| {
                    let t = s as f64 / per_edge as f64;
                    (1.0, 2.0 * ca * (1.0 - t) - 2.0 * cb * t)
                })
                .collect()
        })
        .collect()
}

/// Coefficients read off a fitted network, consistent at every layout vertex. At each end of an
/// edge the three derivatives `D_A`, `D_B` and `T` are corner tangents of boundary curves shared by
/// all patches at that vertex; projected onto one plane (normal to the mean of the patch normals
/// there) they are coplanar, and `D_B + a D_A = b T` is solved exactly for `(a, b)` in that plane.
/// Every edge's condition at a vertex is then met by the same projected tangents, so the
/// conditions around a vertex are compatible whatever its valence and corner angles (Peters'
/// coefficients ask for an affine-regular star instead). Along the edge `a` and `b` are
/// interpolated linearly. Where a corner is degenerate (`D_A` parallel to `T`) or folded
/// (`a ≤ 0`: a corner angle of 180° or more in the plane), the edge keeps Peters' coefficients.
fn adaptive_coefs(
    layout: &QuadLayout,
    holders: &[Holders],
    patches: &[NurbsSurface],
    fallback: &Coefs,
    per_edge: usize,
) -> Coefs {
    let mut vnormal = vec![Vector3::zeros(); layout.corners.len()];
    for (q, quad) in layout.quads.iter().enumerate() {
        for (k, &c) in quad.corners.iter().enumerate() {
            let uv = crate::network::corner_uv(k);
            if let Some(n) = patches[q].normal(uv[0], uv[1]) {
                vnormal[c as usize] += n;
            }
        }
    }
    // Each edge end's (a, b), or None where the corner is degenerate or folded.
    let ends: Vec<[Option<(f64, f64)>; 2]> = holders
        .par_iter()
        .enumerate()
        .map(|(e, hold)| {
            let mut out = [None; 2];
            for (end, t) in [(0usize, 0.0f64), (1, 1.0)] {
                let Some(n) = vnormal[layout.edges[e].ends[end] as usize].try_normalize(1e-300) else {
                    continue;
                };
                let flat = |x: Vector3| x - n * x.dot(&n);
                let mut d = [Vector3::zeros(); 2];
                let mut tan = Vector3::zeros();
                for (h, &(q, k, rev)) in hold.iter().enumerate() {
                    let uv = side_uv(k, rev, t);
                    let der = patches[q].derivatives(uv[0], uv[1], 1);
                    let (d_u, d_v, t_u, t_v) = side_derivatives(k);
                    d[h] = flat(der[1][0] * d_u + der[0][1] * d_v);
                    if h == 0 {
                        let sgn = if rev { -1.0 } else { 1.0 };
                        tan = flat((der[1][0] * t_u + der[0][1] * t_v) * sgn);
                    }
                }
                // D_B + a D_A − b T = 0 in the plane (least squares of the consistent system).
                let (m11, m12, m22) = (d[0].dot(&d[0]), -d[0].dot(&tan), tan.dot(&tan));
                let (r1, r2) = (-d[0].dot(&d[1]), tan.dot(&d[1]));
                let det = m11 * m22 - m12 * m12;
                // Degenerate: |sin| of the angle between D_A and T under ~1°.
                if !(m11 > 0.0 && m22 > 0.0 && det > 3e-4 * m11 * m22) {
                    continue;
                }
                let a = (m22 * r1 - m12 * r2) / det;
                // a ≤ 0 would accept a fold (D_B on D_A's side of the edge).
                if a > 0.05 {
                    out[end] = Some((a, (m11 * r2 - m12 * r1) / det));
                }
            }
            out
        })
        .collect();
    // A vertex takes the read-off coefficients only if every edge end at it has them; otherwise
    // all its edge ends keep Peters' (the two kinds do not fit together at one vertex).
    let mut vertex_ok = vec![true; layout.corners.len()];
    for (e, end) in ends.iter().enumerate() {
        for k in 0..2 {
            if end[k].is_none() {
                vertex_ok[layout.edges[e].ends[k] as usize] = false;
            }
        }
    }
    ends.iter()
        .enumerate()
        .map(|(e, end)| {
            let f = &fallback[e];
            let pick = |k: usize| match end[k] {
                Some(ab) if vertex_ok[layout.edges[e].ends[k] as usize] => ab,
                _ => f[if k == 0 { 0 } else { per_edge }],
            };
            let (e0, e1) = (pick(0), pick(1));
            (0..=per_edge)
                .map(|s| {
                    let t = s as f64 / per_edge as f64;
                    (e0.0 * (1.0 - t) + e1.0 * t, e0.1 * (1.0 - t) + e1.1 * t)
                })
                .collect()
        })
        .collect()
}

/// The G1 condition rows: `a D_A(t) + D_B(t) − b T(t)` at the samples of every edge, one row per
/// sample (a vector condition; x, y and z share the coefficients).
fn g1_rows(holders: &[Holders], num: &Numbering, knots: &[f64], p: usize, coefs: &Coefs) -> Vec<Row> {
    let n = num.n;
    let mut rows = Vec::new();
    for (e, hold) in holders.iter().enumerate() {
        let per_edge = coefs[e].len() - 1;
        for (s, &(ca, cb)) in coefs[e].iter().enumerate() {
            let t = s as f64 / per_edge as f64;
            let mut row: std::collections::BTreeMap<u32, f64> = std::collections::BTreeMap::new();
            for (h, &(q, k, rev)) in hold.iter().enumerate() {
                let uv = side_uv(k, rev, t);
                let lb = local_basis(knots, p, n, uv[0], uv[1]);
                let (d_u, d_v, t_u, t_v) = side_derivatives(k);
                let sgn = if rev { -1.0 } else { 1.0 };
                let scale = if h == 0 { ca } else { 1.0 };
                for r in 0..lb.w * lb.w {
                    let id = num.ids[q][(lb.i0 + r / lb.w) * n + lb.j0 + r % lb.w];
                    let mut c = scale * (d_u * lb.du[r] + d_v * lb.dv[r]);
                    // −b T, taken once (from the first patch; both give the same T).
                    if h == 0 {
                        c -= cb * sgn * (t_u * lb.du[r] + t_v * lb.dv[r]);
                    }
                    if c != 0.0 {
                        *row.entry(id).or_insert(0.0) += c;
                    }
                }
            }
            rows.push(row.into_iter().filter(|&(_, c)| c != 0.0).collect());
        }
    }
    rows
}

/// One least-squares solve for all control points (three right-hand sides, one matrix).
#[allow(clippy::too_many_arguments)]
fn solve_pass(
    num: &Numbering,
    knots: &[f64],
    p: usize,
    data: &[Vec<(Point3, [f64; 2])>],
    g1: &[Row],
    energy: &[f64],
    lambda: f64,
    mu: f64,
) -> Result<Vec<Point3>, ReverseError> {
    let n = num.n;
    let m = n * n;
    let total = num.total;
    // Per quad: lower-triangle triplets of the local m × m matrix and the local right-hand sides.
    type Local = (Vec<Triplet<usize, usize, f64>>, Vec<(usize, [f64; 3])>);
    let locals: Vec<Local> = (0..num.ids.len())
        .into_par_iter()
        .map(|q| {
            let ids = &num.ids[q];
            let mut a = vec![0.0f64; m * m];
            let mut rhs = vec![[0.0f64; 3]; m];
            for (x, uv) in &data[q] {
                let lb = local_basis(knots, p, n, uv[0], uv[1]);
                for ra in 0..lb.w * lb.w {
                    let ia = (lb.i0 + ra / lb.w) * n + lb.j0 + ra % lb.w;
                    let va = lb.val[ra];
                    for c in 0..3 {
                        rhs[ia][c] += va * x[c];
                    }
                    for rb in 0..lb.w * lb.w {
                        let ib = (lb.i0 + rb / lb.w) * n + lb.j0 + rb % lb.w;
                        a[ia * m + ib] += va * lb.val[rb];
                    }
                }
            }
            let scale = lambda * data[q].len().max(1) as f64;
            let mut trip = Vec::with_capacity(m * (m + 1) / 2);
            for ia in 0..m {
                for ib in 0..m {
                    let v = a[ia * m + ib] + scale * energy[ia * m + ib];
                    let (ga, gb) = (ids[ia] as usize, ids[ib] as usize);
                    if v != 0.0 && ga >= gb {
                        trip.push(Triplet::new(ga, gb, v));
                    }
                }
            }
            let r = (0..m).map(|i| (ids[i] as usize, rhs[i])).collect();
            (trip, r)
        })
        .collect();
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::new();
    let mut b = Mat::<f64>::zeros(total, 3);
    for (t, r) in &locals {
        trip.extend_from_slice(t);
        for &(i, v) in r {
            for c in 0..3 {
                b[(i, c)] += v[c];
            }
        }
    }
    drop(locals);
    for row in g1 {
        for &(ia, ca) in row {
            for &(ib, cb) in row {
                if ia >= ib {
                    trip.push(Triplet::new(ia as usize, ib as usize, mu * ca * cb));
                }
            }
        }
    }
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(total, total, &trip)
        .map_err(|e| ReverseError::Fit(format!("assembling the normal equations: {e:?}")))?;
    drop(trip);
    let x = crate::sparse::spd_solve(&mat, b, "the normal equations").map_err(|e| {
        ReverseError::Fit(format!("{e}: a patch without data points? raise the fairness weight"))
    })?;
    Ok((0..total).map(|i| Point3::new(x[(i, 0)], x[(i, 1)], x[(i, 2)])).collect())
}

fn build_patches(
    num: &Numbering,
    knots: &[f64],
    p: usize,
    control: &[Point3],
) -> Result<Vec<NurbsSurface>, ReverseError> {
    let n = num.n;
    num.ids
        .iter()
        .map(|ids| {
            let net: Vec<Point3> = ids.iter().map(|&i| control[i as usize]).collect();
            NurbsSurface::polynomial((p, p), knots.to_vec(), knots.to_vec(), (n, n), net)
                .map_err(ReverseError::from)
        })
        .collect()
}

/// Newton projection of every data point onto its patch (parameters kept in `[0, 1]²`); returns
/// the RMS and the largest residual afterwards.
fn correct_parameters(
    patches: &[NurbsSurface],
    data: &mut [Vec<(Point3, [f64; 2])>],
    steps: usize,
) -> (f64, f64) {
    let per: Vec<(f64, f64, usize)> = patches
        .par_iter()
        .zip(data.par_iter_mut())
        .map(|(s, d)| {
            let mut sum = 0.0;
            let mut max = 0.0f64;
            for (x, uv) in d.iter_mut() {
                *uv = correct(s, x, *uv, steps);
                let r = (s.point(uv[0], uv[1]) - *x).norm();
                sum += r * r;
                max = max.max(r);
            }
            (sum, max, d.len())
        })
        .collect();
    let (mut sum, mut max, mut cnt) = (0.0, 0.0f64, 0usize);
    for (s, m, c) in per {
        sum += s;
        max = max.max(m);
        cnt += c;
    }
    ((sum / cnt.max(1) as f64).sqrt(), max)
}

/// Parameter correction of one data point: a point on a side of its quad (u or v at 0 or 1) slides
/// along that side only, so it stays on the boundary both neighbours share; an interior point
/// whose Newton step would leave the unit square keeps its parameters (its foot point lies on the
/// neighbour patch, which has its own data there).
fn correct(s: &NurbsSurface, x: &Point3, uv: [f64; 2], steps: usize) -> [f64; 2] {
    let on = |t: f64| t == 0.0 || t == 1.0;
    if on(uv[0]) && on(uv[1]) {
        return uv;
    }
    let fixed = if on(uv[0]) {
        Some(0)
    } else if on(uv[1]) {
        Some(1)
    } else {
        None
    };
    let out = project_with(s, x, uv, steps, fixed);
    if fixed.is_none() && (on(out[0]) || on(out[1])) {
        uv
    } else {
        out
    }
}

/// Closest parameters of `x` on `s` near `uv` (Newton on |S − x|², clamped to the unit square;
/// Piegl & Tiller Eq. 6.6).
pub(crate) fn project(s: &NurbsSurface, x: &Point3, uv: [f64; 2], steps: usize) -> [f64; 2] {
    project_with(s, x, uv, steps, None)
}

/// [`project`] with one parameter (0: u, 1: v) optionally held fixed.
fn project_with(
    s: &NurbsSurface,
    x: &Point3,
    mut uv: [f64; 2],
    steps: usize,
    fixed: Option<usize>,
) -> [f64; 2] {
    for _ in 0..steps {
        let d = s.derivatives(uv[0], uv[1], 2);
        let r = d[0][0] - x.coords;
        let (su, sv) = (d[1][0], d[0][1]);
        let (suu, suv, svv) = (d[2][0], d[1][1], d[0][2]);
        let f = su.dot(&r);
        let g = sv.dot(&r);
        let j11 = su.dot(&su) + r.dot(&suu);
        let j12 = su.dot(&sv) + r.dot(&suv);
        let j22 = sv.dot(&sv) + r.dot(&svv);
        let (du, dv) = match fixed {
            Some(0) if j22 > 0.0 => (0.0, -g / j22),
            Some(1) if j11 > 0.0 => (-f / j11, 0.0),
            Some(_) => break,
            None => {
                let det = j11 * j22 - j12 * j12;
                if !(det.is_finite() && det > 0.0) {
                    break;
                }
                (-(j22 * f - j12 * g) / det, -(j11 * g - j12 * f) / det)
            }
        };
        let nu = (uv[0] + du).clamp(0.0, 1.0);
        let nv = (uv[1] + dv).clamp(0.0, 1.0);
        let moved = (nu - uv[0]).abs() + (nv - uv[1]).abs();
        uv = [nu, nv];
        if moved < 1e-12 {
            break;
        }
    }
    uv
}
