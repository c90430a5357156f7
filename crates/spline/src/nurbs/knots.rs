//! Knot operations that leave the shape unchanged: knot insertion and refinement of curves and
//! surfaces (in u or v), decomposition of a curve into Bézier segments, clamping, and degree
//! elevation of curves and surfaces.
//!
//! Methods: Piegl & Tiller, *The NURBS Book*, 2nd ed. (1997): knot refinement, Algorithm A5.4
//! (curves) and A5.5 (surfaces, applied row by row in homogeneous coordinates `Pw = (w·P, w)`);
//! single-knot insertion (A5.1) is refinement by the repeated value; Bézier decomposition is
//! refinement of every interior knot to multiplicity `p`; degree elevation is Algorithm A5.9 (on
//! every line of a surface's net for surfaces).

use super::basis;
use super::{NurbsCurve, NurbsSurface};
use crate::SplineError;
use jawcad_core::Point3;

/// A parametric direction of a surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SurfaceDirection {
    /// The first parameter (the net's slow index `i`).
    U,
    /// The second parameter (the net's fast index `j`).
    V,
}

type Hom = [f64; 4];

#[inline]
fn to_hom(p: &Point3, w: f64) -> Hom {
    [p.x * w, p.y * w, p.z * w, w]
}

#[inline]
fn from_hom(h: &Hom) -> (Point3, f64) {
    (Point3::new(h[0] / h[3], h[1] / h[3], h[2] / h[3]), h[3])
}

/// Number of knots equal to `t`.
pub(crate) fn multiplicity(knots: &[f64], t: f64) -> usize {
    knots.iter().filter(|&&k| k == t).count()
}

/// Checks the values `x` to insert (finite, non-decreasing, inside the domain) and that no knot gets
/// a multiplicity above `p` inside the domain or `p + 1` at its ends.
fn check_insert(what: &str, knots: &[f64], p: usize, count: usize, x: &[f64]) -> Result<(), SplineError> {
    let (a, b) = (knots[p], knots[count]);
    for (i, &t) in x.iter().enumerate() {
        if !t.is_finite() || t < a || t > b {
            return Err(SplineError::InvalidNurbs(format!(
                "{what}: knot {i} to insert ({t}) is outside the domain [{a}, {b}]"
            )));
        }
        if i > 0 && t < x[i - 1] {
            return Err(SplineError::InvalidNurbs(format!(
                "{what}: knots to insert must be non-decreasing: {t} after {}",
                x[i - 1]
            )));
        }
        let m = multiplicity(knots, t) + multiplicity(x, t);
        let cap = if t == a || t == b { p + 1 } else { p };
        if m > cap {
            return Err(SplineError::InvalidNurbs(format!(
                "{what}: inserting {t} would give it multiplicity {m} (at most {cap} allowed for degree {p})"
            )));
        }
    }
    Ok(())
}

/// Algorithm A5.4: refines knot vector `u` (degree `p`, control points `pw`) with the sorted values
/// `x` (already checked). Returns the new knots and control points.
fn refine_hom(p: usize, u: &[f64], pw: &[Hom], x: &[f64]) -> (Vec<f64>, Vec<Hom>) {
    if x.is_empty() {
        return (u.to_vec(), pw.to_vec());
    }
    let n = pw.len() - 1;
    let m = n + p + 1;
    let r = x.len() - 1;
    let a = basis::find_span(u, p, n + 1, x[0]);
    let b = basis::find_span(u, p, n + 1, x[r]) + 1;
    let mut ubar = vec![0.0; m + r + 2];
    let mut qw = vec![[0.0; 4]; n + r + 2];
    qw[..=(a - p)].copy_from_slice(&pw[..=(a - p)]);
    for j in (b - 1)..=n {
        qw[j + r + 1] = pw[j];
    }
    ubar[..=a].copy_from_slice(&u[..=a]);
    for j in (b + p)..=m {
        ubar[j + r + 1] = u[j];
    }
    let mut i = b + p - 1;
    let mut k = b + p + r;
    for j in (0..=r).rev() {
        while x[j] <= u[i] && i > a {
            qw[k - p - 1] = pw[i - p - 1];
            ubar[k] = u[i];
            k -= 1;
            i -= 1;
        }
        qw[k - p - 1] = qw[k - p];
        for l in 1..=p {
            let ind = k - p + l;
            let alfa = ubar[k + l] - x[j];
            if alfa == 0.0 {
                qw[ind - 1] = qw[ind];
            } else {
                let alfa = alfa / (ubar[k + l] - u[i + l - p]);
                let (lo, hi) = (qw[ind - 1], qw[ind]);
                for d in 0..4 {
                    qw[ind - 1][d] = alfa * lo[d] + (1.0 - alfa) * hi[d];
                }
            }
        }
        ubar[k] = x[j];
        k -= 1;
    }
    (ubar, qw)
}

/// Algorithm A5.9: degree elevation of a curve by `t`. Returns the new knots and control points.
// The loops stay index-for-index with the published algorithm so that it can be checked line by line.
#[allow(clippy::needless_range_loop, clippy::explicit_counter_loop)]
fn elevate_hom(p: usize, u: &[f64], pw: &[Hom], t: usize) -> (Vec<f64>, Vec<Hom>) {
    let n = pw.len() - 1;
    let m = n + p + 1;
    let ph = p + t;
    let ph2 = ph / 2;
    // Bézier degree-elevation coefficients.
    let bin = |a: usize, b: usize| -> f64 {
        let b = b.min(a - b);
        let mut r = 1.0f64;
        for i in 0..b {
            r = r * (a - i) as f64 / (i + 1) as f64;
        }
        r.round()
    };
    let mut bezalfs = vec![vec![0.0f64; p + 1]; ph + 1];
    bezalfs[0][0] = 1.0;
    bezalfs[ph][p] = 1.0;
    for i in 1..=ph2 {
        let inv = 1.0 / bin(ph, i);
        let mpi = p.min(i);
        for j in i.saturating_sub(t)..=mpi {
            bezalfs[i][j] = inv * bin(p, j) * bin(t, i - j);
        }
    }
    for i in (ph2 + 1)..ph {
        let mpi = p.min(i);
        for j in i.saturating_sub(t)..=mpi {
            bezalfs[i][j] = bezalfs[ph - i][p - j];
        }
    }
    // Upper bound of the output sizes: every distinct knot gains t in multiplicity.
    let distinct = 1 + u.windows(2).filter(|w| w[1] != w[0]).count();
    let cap_q = pw.len() + distinct * t + 1;
    let mut qw: Vec<Hom> = vec![[0.0; 4]; cap_q];
    let mut uh: Vec<f64> = vec![0.0; cap_q + ph + 1];
    let mut bpts: Vec<Hom> = vec![[0.0; 4]; p + 1];
    let mut ebpts: Vec<Hom> = vec![[0.0; 4]; ph + 1];
    let mut nextbpts: Vec<Hom> = vec![[0.0; 4]; p.saturating_sub(1).max(1)];
    let mut alfs = vec![0.0f64; p.saturating_sub(1).max(1)];

    let mut mh = ph;
    let mut kind = ph + 1;
    let mut r: isize = -1;
    let mut a = p;
    let mut b = p + 1;
    let mut cind = 1usize;
    let mut ua = u[0];
    qw[0] = pw[0];
    for item in uh.iter_mut().take(ph + 1) {
        *item = ua;
    }
    bpts[..=p].copy_from_slice(&pw[..=p]);
    while b < m {
        let i = b;
        while b < m && u[b] == u[b + 1] {
            b += 1;
        }
        let mul = b - i + 1;
        mh += mul + t;
        let ub = u[b];
        let oldr = r;
        r = p as isize - mul as isize;
        let lbz = if oldr > 0 { ((oldr + 2) / 2) as usize } else { 1 };
        let rbz = if r > 0 { ph - ((r + 1) / 2) as usize } else { ph };
        if r > 0 {
            // Insert knot ub r times.
            let numer = ub - ua;
            let ru = r as usize;
            for k in (mul + 1..=p).rev() {
                alfs[k - mul - 1] = numer / (u[a + k] - ua);
            }
            for j in 1..=ru {
                let save = ru - j;
                let s = mul + j;
                for k in (s..=p).rev() {
                    let al = alfs[k - s];
                    for d in 0..4 {
                        bpts[k][d] = al * bpts[k][d] + (1.0 - al) * bpts[k - 1][d];
                    }
                }
                nextbpts[save] = bpts[p];
            }
        }
        // Degree-elevate the Bézier segment.
        for i in lbz..=ph {
            ebpts[i] = [0.0; 4];
            let mpi = p.min(i);
            for j in i.saturating_sub(t)..=mpi {
                for d in 0..4 {
                    ebpts[i][d] += bezalfs[i][j] * bpts[j][d];
                }
            }
        }
        if oldr > 1 {
            // Remove knot u = ua oldr − 1 times.
            let oldr_u = oldr as usize;
            let mut first = kind - 2;
            let mut last = kind;
            let den = ub - ua;
            let bet = (ub - uh[kind - 1]) / den;
            for tr in 1..oldr_u {
                let mut i = first;
                let mut j = last;
                let mut kj = j - kind + 1;
                while (j as isize - i as isize) > tr as isize {
                    if i < cind {
                        let alf = (ub - uh[i]) / (ua - uh[i]);
                        for d in 0..4 {
                            qw[i][d] = alf * qw[i][d] + (1.0 - alf) * qw[i - 1][d];
                        }
                    }
                    if j >= lbz {
                        if (j as isize - tr as isize) <= (kind as isize - ph as isize + oldr) {
                            let gam = (ub - uh[j - tr]) / den;
                            for d in 0..4 {
                                ebpts[kj][d] = gam * ebpts[kj][d] + (1.0 - gam) * ebpts[kj + 1][d];
                            }
                        } else {
                            for d in 0..4 {
                                ebpts[kj][d] = bet * ebpts[kj][d] + (1.0 - bet) * ebpts[kj + 1][d];
                            }
                        }
                    }
                    i += 1;
                    j -= 1;
                    kj = kj.wrapping_sub(1);
                }
                first -= 1;
                last += 1;
            }
        }
        if a != p {
            // Load the knot ua.
            for _ in 0..(ph as isize - oldr) as usize {
                uh[kind] = ua;
                kind += 1;
            }
        }
        for j in lbz..=rbz {
            qw[cind] = ebpts[j];
            cind += 1;
        }
        if b < m {
            // Set up for the next pass.
            let ru = r.max(0) as usize;
            bpts[..ru].copy_from_slice(&nextbpts[..ru]);
            for j in ru..=p {
                bpts[j] = pw[b - p + j];
            }
            a = b;
            b += 1;
            ua = ub;
        } else {
            for _ in 0..=ph {
                uh[kind] = ub;
                kind += 1;
            }
        }
    }
    let nh = mh - ph - 1;
    qw.truncate(nh + 1);
    uh.truncate(mh + 1);
    (uh, qw)
}

impl NurbsCurve {
    fn hom(&self) -> Vec<Hom> {
        self.control.iter().zip(&self.weights).map(|(p, &w)| to_hom(p, w)).collect()
    }

    fn from_hom_parts(degree: usize, knots: Vec<f64>, qw: &[Hom]) -> NurbsCurve {
        let (control, weights) = qw.iter().map(from_hom).unzip();
        NurbsCurve { degree, knots, control, weights }
    }

    /// Number of knots equal to `t` (exact comparison).
    pub fn knot_multiplicity(&self, t: f64) -> usize {
        multiplicity(&self.knots, t)
    }

    /// Inserts the knot `t` `times` times (Piegl & Tiller A5.1 via A5.4); the curve's shape and
    /// parametrisation are unchanged. Errors: `t` outside the domain or not finite, or a resulting
    /// multiplicity above the degree (above degree + 1 at the domain's ends).
    pub fn insert_knot(&self, t: f64, times: usize) -> Result<NurbsCurve, SplineError> {
        self.refine_knots(&vec![t; times])
    }

    /// Inserts all the values of `x` (non-decreasing, inside the domain) at once (knot refinement,
    /// A5.4). The shape is unchanged. Errors as [`NurbsCurve::insert_knot`].
    pub fn refine_knots(&self, x: &[f64]) -> Result<NurbsCurve, SplineError> {
        check_insert("knot refinement", &self.knots, self.degree, self.control.len(), x)?;
        let (knots, qw) = refine_hom(self.degree, &self.knots, &self.hom(), x);
        Ok(Self::from_hom_parts(self.degree, knots, &qw))
    }

    /// Splits the curve into its Bézier segments (one per non-empty knot span of the domain), each
    /// a NURBS curve of the same degree on clamped knots `[a; p+1] ∪ [b; p+1]` over its span `[a, b]`.
    pub fn bezier_segments(&self) -> Vec<NurbsCurve> {
        let p = self.degree;
        let (a, b) = self.domain();
        // Clamp the ends and bring every interior knot to multiplicity p.
        let mut x = Vec::new();
        let mut distinct: Vec<f64> = Vec::new();
        for &k in &self.knots[p..=self.control.len()] {
            if distinct.last() != Some(&k) {
                distinct.push(k);
            }
        }
        for &k in &distinct {
            let have = multiplicity(&self.knots, k);
            let want = if k == a || k == b { p + 1 } else { p };
            // At the ends, count only the knots on the domain's side (an unclamped end may repeat
            // the value outside the domain only through equal knots, which count the same).
            for _ in have..want {
                x.push(k);
            }
        }
        let (knots, qw) = refine_hom(p, &self.knots, &self.hom(), &x);
        // Control points of the first non-empty span.
        let start = basis::find_span(&knots, p, qw.len(), a) - p;
        let mut out = Vec::with_capacity(distinct.len().saturating_sub(1));
        for (s, w) in distinct.windows(2).enumerate() {
            let first = start + s * p;
            // Control points first..=first + p belong to span s (knots a..b of that span).
            let seg = &qw[first..=first + p];
            let mut kn = vec![w[0]; p + 1];
            kn.extend(std::iter::repeat_n(w[1], p + 1));
            out.push(Self::from_hom_parts(p, kn, seg));
        }
        out
    }

    /// The same curve raised to degree `degree + by` (Piegl & Tiller A5.9): shape and
    /// parametrisation unchanged, every knot's multiplicity raised by `by`. Errors: a resulting
    /// degree above [`basis::MAX_DEGREE`].
    pub fn elevate_degree(&self, by: usize) -> Result<NurbsCurve, SplineError> {
        if by == 0 {
            return Ok(self.clone());
        }
        if self.degree + by > basis::MAX_DEGREE {
            return Err(SplineError::InvalidNurbs(format!(
                "degree elevation: degree {} + {by} is above the supported maximum {}",
                self.degree,
                basis::MAX_DEGREE
            )));
        }
        // A5.9 assumes clamped ends; clamp first (shape-preserving) and cut the outer knots.
        let c = self.clamped();
        let (knots, qw) = elevate_hom(c.degree, &c.knots, &c.hom(), by);
        Ok(Self::from_hom_parts(c.degree + by, knots, &qw))
    }

    /// The same curve on a knot vector clamped at both ends of its domain (knots inserted at the
    /// ends to multiplicity `p + 1`, the control points outside the domain dropped).
    pub fn clamped(&self) -> NurbsCurve {
        let (knots, qw) = clamp_hom(self.degree, &self.knots, &self.hom());
        Self::from_hom_parts(self.degree, knots, &qw)
    }
}

/// Clamps knot vector `u` (degree `p`) at both ends of its domain: inserts the ends up to
/// multiplicity `p + 1` and drops the knots and control points outside the domain.
fn clamp_hom(p: usize, u: &[f64], pw: &[Hom]) -> (Vec<f64>, Vec<Hom>) {
    let (a, b) = (u[p], u[pw.len()]);
    let mut x = Vec::new();
    for _ in multiplicity(u, a)..p + 1 {
        x.push(a);
    }
    for _ in multiplicity(u, b)..p + 1 {
        x.push(b);
    }
    let (knots, qw) = refine_hom(p, u, pw, &x);
    // Keep the control points of the non-empty spans and their knots.
    let first = basis::find_span(&knots, p, qw.len(), a);
    let last = basis::find_span(&knots, p, qw.len(), b);
    let start = first - p;
    let ncp = last - start + 1;
    (knots[start..=last + p + 1].to_vec(), qw[start..start + ncp].to_vec())
}

impl NurbsSurface {
    /// Inserts the knot `t` `times` times in direction `dir` (shape unchanged). Errors as
    /// [`NurbsCurve::insert_knot`].
    pub fn insert_knot(
        &self,
        dir: SurfaceDirection,
        t: f64,
        times: usize,
    ) -> Result<NurbsSurface, SplineError> {
        self.refine_knots(dir, &vec![t; times])
    }

    /// Inserts all the values `x` (non-decreasing, inside the domain) in direction `dir` (knot
    /// refinement, Piegl & Tiller A5.5: A5.4 on every row of the net in homogeneous coordinates).
    pub fn refine_knots(&self, dir: SurfaceDirection, x: &[f64]) -> Result<NurbsSurface, SplineError> {
        let (nu, nv) = (self.count_u, self.count_v);
        let hom: Vec<Hom> = self.control.iter().zip(&self.weights).map(|(p, &w)| to_hom(p, w)).collect();
        let mut s = self.clone();
        match dir {
            SurfaceDirection::U => {
                check_insert("knot refinement (u)", &self.knots_u, self.degree_u, nu, x)?;
                let new_nu = nu + x.len();
                let mut out = vec![[0.0; 4]; new_nu * nv];
                let mut col = vec![[0.0; 4]; nu];
                let mut knots = self.knots_u.clone();
                for j in 0..nv {
                    for i in 0..nu {
                        col[i] = hom[i * nv + j];
                    }
                    let (k, q) = refine_hom(self.degree_u, &self.knots_u, &col, x);
                    for i in 0..new_nu {
                        out[i * nv + j] = q[i];
                    }
                    knots = k;
                }
                s.knots_u = knots;
                s.count_u = new_nu;
                (s.control, s.weights) = out.iter().map(from_hom).unzip();
            }
            SurfaceDirection::V => {
                check_insert("knot refinement (v)", &self.knots_v, self.degree_v, nv, x)?;
                let new_nv = nv + x.len();
                let mut out = Vec::with_capacity(nu * new_nv);
                let mut knots = self.knots_v.clone();
                for i in 0..nu {
                    let (k, q) = refine_hom(self.degree_v, &self.knots_v, &hom[i * nv..(i + 1) * nv], x);
                    out.extend_from_slice(&q);
                    knots = k;
                }
                s.knots_v = knots;
                s.count_v = new_nv;
                (s.control, s.weights) = out.iter().map(from_hom).unzip();
            }
        }
        Ok(s)
    }

    /// Applies `op` (knots, homogeneous points → knots, points) to every line of the net in
    /// direction `dir` (columns for u, rows for v).
    fn map_lines(
        &self,
        dir: SurfaceDirection,
        op: impl Fn(&[f64], &[Hom]) -> (Vec<f64>, Vec<Hom>),
    ) -> NurbsSurface {
        let (nu, nv) = (self.count_u, self.count_v);
        let hom: Vec<Hom> = self.control.iter().zip(&self.weights).map(|(p, &w)| to_hom(p, w)).collect();
        let mut s = self.clone();
        match dir {
            SurfaceDirection::U => {
                let mut col = vec![[0.0; 4]; nu];
                let mut lines = Vec::with_capacity(nv);
                for j in 0..nv {
                    for i in 0..nu {
                        col[i] = hom[i * nv + j];
                    }
                    lines.push(op(&self.knots_u, &col));
                }
                let new_nu = lines[0].1.len();
                let mut out = vec![[0.0; 4]; new_nu * nv];
                for (j, (_, q)) in lines.iter().enumerate() {
                    for i in 0..new_nu {
                        out[i * nv + j] = q[i];
                    }
                }
                s.knots_u = lines.swap_remove(0).0;
                s.count_u = new_nu;
                (s.control, s.weights) = out.iter().map(from_hom).unzip();
            }
            SurfaceDirection::V => {
                let mut out = Vec::new();
                let mut knots = Vec::new();
                for i in 0..nu {
                    let (k, q) = op(&self.knots_v, &hom[i * nv..(i + 1) * nv]);
                    out.extend_from_slice(&q);
                    knots = k;
                }
                s.count_v = out.len() / nu;
                s.knots_v = knots;
                (s.control, s.weights) = out.iter().map(from_hom).unzip();
            }
        }
        s
    }

    /// The same surface on knot vectors clamped at both ends of its domain in both directions.
    pub fn clamped(&self) -> NurbsSurface {
        let (p, q) = (self.degree_u, self.degree_v);
        self.map_lines(SurfaceDirection::U, |k, pw| clamp_hom(p, k, pw))
            .map_lines(SurfaceDirection::V, |k, pw| clamp_hom(q, k, pw))
    }

    /// The same surface with its degree in direction `dir` raised by `by` (Piegl & Tiller §5.5:
    /// A5.9 on every line of the net; the knots are clamped first). Errors: a resulting degree above
    /// [`basis::MAX_DEGREE`].
    pub fn elevate_degree(&self, dir: SurfaceDirection, by: usize) -> Result<NurbsSurface, SplineError> {
        let p = match dir {
            SurfaceDirection::U => self.degree_u,
            SurfaceDirection::V => self.degree_v,
        };
        if by == 0 {
            return Ok(self.clone());
        }
        if p + by > basis::MAX_DEGREE {
            return Err(SplineError::InvalidNurbs(format!(
                "degree elevation: degree {p} + {by} is above the supported maximum {}",
                basis::MAX_DEGREE
            )));
        }
        let mut s = self.map_lines(dir, |k, pw| {
            let (kc, qc) = clamp_hom(p, k, pw);
            elevate_hom(p, &kc, &qc, by)
        });
        match dir {
            SurfaceDirection::U => s.degree_u += by,
            SurfaceDirection::V => s.degree_v += by,
        }
        Ok(s)
    }
}

/// Algorithm A5.8: removes the knot `u = knots[r]` (multiplicity `s`) up to `num` times from
/// `(knots, pw)` in place, as long as the homogeneous control points change by at most `tol`.
/// Returns the number of removals done.
// The loops stay index-for-index with the published algorithm so that it can be checked line by line.
#[allow(clippy::needless_range_loop)]
fn remove_hom(
    p: usize,
    knots: &mut Vec<f64>,
    pw: &mut Vec<Hom>,
    r: usize,
    s: usize,
    num: usize,
    tol: f64,
) -> usize {
    let n = pw.len() - 1;
    let m = n + p + 1;
    let u = knots[r];
    let ord = p + 1;
    let fout = (2 * r - s - p) / 2;
    let mut last = r - s;
    let mut first = r - p;
    let dist4 = |a: &Hom, b: &Hom| ((0..4).map(|d| (a[d] - b[d]) * (a[d] - b[d])).sum::<f64>()).sqrt();
    let mut temp = vec![[0.0f64; 4]; 2 * p + 1];
    let mut t = 0;
    while t < num {
        let off = first - 1;
        temp[0] = pw[off];
        temp[last + 1 - off] = pw[last + 1];
        let (mut i, mut j) = (first, last);
        let (mut ii, mut jj) = (1usize, last - off);
        while j as isize - i as isize > t as isize {
            let alfi = (u - knots[i]) / (knots[i + ord + t] - knots[i]);
            let alfj = (u - knots[j - t]) / (knots[j + ord] - knots[j - t]);
            for d in 0..4 {
                temp[ii][d] = (pw[i][d] - (1.0 - alfi) * temp[ii - 1][d]) / alfi;
                temp[jj][d] = (pw[j][d] - alfj * temp[jj + 1][d]) / (1.0 - alfj);
            }
            i += 1;
            ii += 1;
            j -= 1;
            jj -= 1;
        }
        let removable = if (j as isize - i as isize) < t as isize {
            dist4(&temp[ii - 1], &temp[jj + 1]) <= tol
        } else {
            let alfi = (u - knots[i]) / (knots[i + ord + t] - knots[i]);
            let mut q = [0.0; 4];
            for d in 0..4 {
                q[d] = alfi * temp[ii + t + 1][d] + (1.0 - alfi) * temp[ii - 1][d];
            }
            dist4(&pw[i], &q) <= tol
        };
        if !removable {
            break;
        }
        let (mut i, mut j) = (first, last);
        while j as isize - i as isize > t as isize {
            pw[i] = temp[i - off];
            pw[j] = temp[j - off];
            i += 1;
            j -= 1;
        }
        first -= 1;
        last += 1;
        t += 1;
    }
    if t == 0 {
        return 0;
    }
    for k in (r + 1)..=m {
        knots[k - t] = knots[k];
    }
    let mut j = fout;
    let mut i = j;
    for k in 1..t {
        if k % 2 == 1 {
            i += 1;
        } else {
            j -= 1;
        }
    }
    for k in (i + 1)..=n {
        pw[j] = pw[k];
        j += 1;
    }
    knots.truncate(m + 1 - t);
    pw.truncate(n + 1 - t);
    t
}

impl NurbsCurve {
    /// Removes the interior knot `t` up to `times` times, as long as the curve moves by at most
    /// `tol_mm` (Piegl & Tiller A5.8, with the homogeneous tolerance of their Eq. 5.30:
    /// `tol_mm · w_min / (1 + max |P|)`). Returns the new curve and the number of removals made
    /// (0 if `t` is not an interior knot or cannot be removed within the tolerance).
    pub fn remove_knot(&self, t: f64, times: usize, tol_mm: f64) -> (NurbsCurve, usize) {
        let p = self.degree;
        let (a, b) = self.domain();
        let s = multiplicity(&self.knots, t);
        if t.is_nan() || t <= a || t >= b || s == 0 || times == 0 || tol_mm.is_nan() || tol_mm < 0.0 {
            return (self.clone(), 0);
        }
        let r = self.knots.iter().rposition(|&k| k == t).unwrap_or(0);
        let wmin = self.weights.iter().fold(f64::INFINITY, |m, &w| m.min(w));
        let pmax = self.control.iter().fold(0.0f64, |m, q| m.max(q.coords.norm()));
        let tol = tol_mm * wmin / (1.0 + pmax);
        let mut knots = self.knots.clone();
        let mut pw = self.hom();
        let done = remove_hom(p, &mut knots, &mut pw, r, s, times.min(s), tol);
        (Self::from_hom_parts(p, knots, &pw), done)
    }
}
