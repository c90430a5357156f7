//! The thin-plate (fairness) energy of a polynomial tensor-product B-spline surface as a quadratic
//! form in its control values, and the 1-D Gram matrices it is built from.
//!
//! For one coordinate `S(u, v) = Σ c_ij N_i(u) M_j(v)` the energy
//! `∫∫ (S_uu² + 2 S_uv² + S_vv²) du dv` over the parameter domain is `cᵀ E c` with
//! `E = G2u ⊗ G0v + 2 G1u ⊗ G1v + G0u ⊗ G2v`, where `Gd[i][k] = ∫ N_i^(d) N_k^(d)` are the Gram
//! matrices of the basis derivatives in each direction (the linearised bending energy of a thin
//! plate; Greiner 1994, "Variational design and fairing of spline surfaces", and Piegl & Tiller
//! §9.4 on fairness-weighted least squares). The 1-D integrals are exact: Gauss–Legendre quadrature
//! with `p + 1` points per knot span integrates the degree-`2p` products exactly (Golub & Welsch
//! 1969 for the rule; nodes found here by Newton's iteration on the Legendre recurrence).

use super::basis::{self, MAX_DEGREE};

/// Gauss–Legendre nodes and weights on `[-1, 1]` for `n ≥ 1` points (exact for polynomials of
/// degree `2n − 1`). Nodes ascending; accurate to a few ulps.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let m = n.div_ceil(2);
    for i in 0..m {
        // Tricomi's initial guess for the i-th largest root.
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // Legendre recurrence: P_n(z) and its derivative.
            let (mut p0, mut p1) = (1.0f64, z);
            if n == 1 {
                p1 = z;
                p0 = 1.0;
            } else {
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
            }
            // p1 = P_n, p0 = P_{n-1}.
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() <= 1e-16 * z.abs().max(1.0) {
                break;
            }
        }
        if n == 1 {
            z = 0.0;
            dp = 1.0;
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    if n % 2 == 1 {
        x[n / 2] = 0.0;
    }
    (x, w)
}

/// The Gram matrices `G0, G1, G2` of a B-spline basis and of its first and second derivatives over
/// the domain `[knots[p], knots[n]]`: `gd[i * n + k] = ∫ N_i^(d)(t) N_k^(d)(t) dt`, dense `n × n`,
/// row-major, `n = knots.len() − p − 1`. For `p < 2` the second derivatives vanish inside the spans
/// (their Dirac parts at the knots are not counted). The caller checks the knots (see
/// [`thin_plate_energy`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Gram {
    /// Number of basis functions `n`.
    pub n: usize,
    /// `[G0, G1, G2]`, each `n × n` row-major.
    pub g: [Vec<f64>; 3],
}

/// Computes the [`Gram`] matrices of the degree-`p` basis on `knots` (valid knots assumed:
/// `knots.len() ≥ 2p + 2`, non-decreasing, `p ≤ MAX_DEGREE`).
pub fn gram_matrices(knots: &[f64], p: usize) -> Gram {
    let n = knots.len() - p - 1;
    let mut g = [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]];
    let (gx, gw) = gauss_legendre(p + 1);
    let w = p + 1;
    let mut ders = [0.0f64; (MAX_DEGREE + 1) * 3];
    let nd = 2.min(p);
    for span in p..n {
        let (a, b) = (knots[span], knots[span + 1]);
        if b <= a {
            continue;
        }
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        for (&x, &wq) in gx.iter().zip(&gw) {
            let t = mid + half * x;
            basis::basis_derivatives(knots, p, span, t, nd, &mut ders);
            let f = wq * half;
            for (d, gd) in g.iter_mut().enumerate().take(nd + 1) {
                let row = &ders[d * w..(d + 1) * w];
                for r in 0..w {
                    let fr = f * row[r];
                    let i = span - p + r;
                    for s in 0..w {
                        gd[i * n + span - p + s] += fr * row[s];
                    }
                }
            }
        }
    }
    Gram { n, g }
}

/// The dense symmetric `(nu·nv)²` matrix `E` (row-major, control index `i * nv + j`, u slow) with
/// `cᵀ E c = ∫∫ (S_uu² + 2 S_uv² + S_vv²) du dv` over the parameter domain
/// `[knots_u[p], knots_u[nu]] × [knots_v[q], knots_v[nv]]` for one coordinate of the polynomial
/// B-spline surface of degrees `(p, q)` on these knots with control values `c`. Exact up to
/// round-off (Gauss–Legendre with `p + 1`, `q + 1` points per span). Returns an empty vector if a
/// knot vector is not valid for its degree (the checks of [`super::NurbsCurve::new`]).
pub fn thin_plate_energy(knots_u: &[f64], p: usize, knots_v: &[f64], q: usize) -> Vec<f64> {
    let valid = |k: &[f64], d: usize| {
        k.len() > d + 1 && super::check_knots("thin-plate energy", k, d, k.len() - d - 1).is_ok()
    };
    if !valid(knots_u, p) || !valid(knots_v, q) {
        return Vec::new();
    }
    let gu = gram_matrices(knots_u, p);
    let gv = gram_matrices(knots_v, q);
    kron_energy(&gu, &gv)
}

/// `E = G2u ⊗ G0v + 2 G1u ⊗ G1v + G0u ⊗ G2v` (row-major, index `i * nv + j`).
pub(crate) fn kron_energy(gu: &Gram, gv: &Gram) -> Vec<f64> {
    let (nu, nv) = (gu.n, gv.n);
    let nc = nu * nv;
    let mut e = vec![0.0; nc * nc];
    for i in 0..nu {
        for k in 0..nu {
            let (a0, a1, a2) = (gu.g[0][i * nu + k], gu.g[1][i * nu + k], gu.g[2][i * nu + k]);
            if a0 == 0.0 && a1 == 0.0 && a2 == 0.0 {
                continue;
            }
            for j in 0..nv {
                let row = (i * nv + j) * nc + k * nv;
                for l in 0..nv {
                    let jl = j * nv + l;
                    e[row + l] = a2 * gv.g[0][jl] + 2.0 * a1 * gv.g[1][jl] + a0 * gv.g[2][jl];
                }
            }
        }
    }
    e
}

/// `cᵀ E c` summed over the three coordinates of a polynomial surface's control points: its
/// thin-plate energy `∫∫ |S_uu|² + 2|S_uv|² + |S_vv|²` (weights are ignored: exact for polynomial
/// surfaces). Returns `None` for a rational surface.
pub fn surface_thin_plate_energy(s: &super::NurbsSurface) -> Option<f64> {
    if s.is_rational() {
        return None;
    }
    let (p, q) = s.degrees();
    let gu = gram_matrices(s.knots_u(), p);
    let gv = gram_matrices(s.knots_v(), q);
    let (nu, nv) = (s.count_u(), s.count_v());
    let c = s.control_points();
    // Apply E without forming it: E c = Σ_terms (Au ⊗ Av) c.
    let mut total = 0.0;
    for d in 0..3 {
        let x: Vec<f64> = c.iter().map(|pt| pt[d]).collect();
        for (ta, tb, f) in [(2usize, 0usize, 1.0), (1, 1, 2.0), (0, 2, 1.0)] {
            let (a, b) = (&gu.g[ta], &gv.g[tb]);
            // y = A X Bᵀ with X the nu × nv matrix of values; energy term = Σ X ∘ y.
            let mut xb = vec![0.0; nu * nv];
            for i in 0..nu {
                for l in 0..nv {
                    let mut s = 0.0;
                    for j in 0..nv {
                        s += x[i * nv + j] * b[l * nv + j];
                    }
                    xb[i * nv + l] = s;
                }
            }
            let mut acc = 0.0;
            for i in 0..nu {
                for k in 0..nu {
                    let aik = a[i * nu + k];
                    if aik == 0.0 {
                        continue;
                    }
                    for l in 0..nv {
                        acc += x[i * nv + l] * aik * xb[k * nv + l];
                    }
                }
            }
            total += f * acc;
        }
    }
    Some(total)
}

/// `∫ |C''(t)|² dt` over the domain of a polynomial curve (`None` if rational).
pub fn curve_bending_energy(c: &super::NurbsCurve) -> Option<f64> {
    if c.is_rational() {
        return None;
    }
    let g = gram_matrices(c.knots(), c.degree());
    let n = g.n;
    let pts = c.control_points();
    let mut total = 0.0;
    for i in 0..n {
        for k in 0..n {
            let a = g.g[2][i * n + k];
            if a != 0.0 {
                total += a * pts[i].coords.dot(&pts[k].coords);
            }
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_monomials() {
        for n in 1..=16 {
            let (x, w) = gauss_legendre(n);
            for k in 0..(2 * n) {
                let s: f64 = x.iter().zip(&w).map(|(&xi, &wi)| wi * xi.powi(k as i32)).sum();
                let exact = if k % 2 == 1 { 0.0 } else { 2.0 / (k as f64 + 1.0) };
                assert!((s - exact).abs() < 1e-14, "n {n} k {k}: {s} vs {exact}");
            }
            assert!(x.windows(2).all(|p| p[0] < p[1]));
        }
        // Published 3-point rule: ±sqrt(3/5) with weight 5/9, 0 with 8/9.
        let (x, w) = gauss_legendre(3);
        assert!((x[2] - 0.6f64.sqrt()).abs() < 1e-16 && (w[1] - 8.0 / 9.0).abs() < 1e-15);
    }
}
