//! B-spline basis functions and their derivatives (Piegl & Tiller 1997, Algorithms A2.1–A2.3).
//!
//! These are the building blocks of every NURBS evaluation and fit in jawcad. `knots` is a
//! non-decreasing knot vector, `degree` the degree `p`, `count` the number of control points `n + 1`
//! (so `knots.len() == count + degree + 1`).

/// The knot span index `i` with `knots[i] <= u < knots[i + 1]` inside `[knots[p], knots[count]]`
/// (Algorithm A2.1); `u` at or beyond the end gives the last non-empty span, below the start the
/// first. Binary search, `O(log n)`.
pub fn find_span(knots: &[f64], degree: usize, count: usize, u: f64) -> usize {
    let n = count - 1;
    if u >= knots[n + 1] {
        // The last span with knots[i] < knots[i + 1].
        let mut i = n;
        while i > degree && knots[i] >= knots[n + 1] {
            i -= 1;
        }
        return i;
    }
    if u <= knots[degree] {
        let mut i = degree;
        while i < n && knots[i + 1] <= knots[degree] {
            i += 1;
        }
        return i;
    }
    let (mut lo, mut hi) = (degree, n + 1);
    let mut mid = (lo + hi) / 2;
    while u < knots[mid] || u >= knots[mid + 1] {
        if u < knots[mid] {
            hi = mid;
        } else {
            lo = mid;
        }
        mid = (lo + hi) / 2;
    }
    mid
}

/// The `degree + 1` non-zero basis functions `N_{span-p..=span, p}(u)` (Algorithm A2.2) written
/// into `out[..=degree]`.
pub fn basis_functions(knots: &[f64], degree: usize, span: usize, u: f64, out: &mut [f64]) {
    let p = degree;
    let mut left = [0.0f64; MAX_DEGREE + 1];
    let mut right = [0.0f64; MAX_DEGREE + 1];
    out[0] = 1.0;
    for j in 1..=p {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            let temp = out[r] / (right[r + 1] + left[j - r]);
            out[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        out[j] = saved;
    }
}

/// Largest degree the stack-allocated basis routines support.
pub const MAX_DEGREE: usize = 15;

/// The non-zero basis functions and their derivatives up to order `nd` (Algorithm A2.3):
/// `ders[k * (degree + 1) + j]` is the k-th derivative of `N_{span-p+j, p}` at `u`, for
/// `k in 0..=nd` (derivatives above the degree are zero). `ders` must hold `(nd + 1) * (degree + 1)`
/// values.
pub fn basis_derivatives(knots: &[f64], degree: usize, span: usize, u: f64, nd: usize, ders: &mut [f64]) {
    let p = degree;
    let w = p + 1;
    let mut ndu = [[0.0f64; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    let mut left = [0.0f64; MAX_DEGREE + 1];
    let mut right = [0.0f64; MAX_DEGREE + 1];
    ndu[0][0] = 1.0;
    for j in 1..=p {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for d in ders[..(nd + 1) * w].iter_mut() {
        *d = 0.0;
    }
    for j in 0..=p {
        ders[j] = ndu[j][p];
    }
    let mut a = [[0.0f64; MAX_DEGREE + 1]; 2];
    for r in 0..=p {
        let (mut s1, mut s2) = (0usize, 1usize);
        a[0][0] = 1.0;
        for k in 1..=nd.min(p) {
            let mut d = 0.0;
            let rk = r as isize - k as isize;
            let pk = p - k;
            if r >= k {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                d = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if r as isize - 1 <= pk as isize { k - 1 } else { p - r };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k * w + r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    let mut fac = p as f64;
    for k in 1..=nd.min(p) {
        for j in 0..=p {
            ders[k * w + j] *= fac;
        }
        fac *= (p - k) as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bernstein polynomials of degree 3 on [0, 1] and their derivatives, in closed form.
    #[test]
    fn cubic_bezier_basis_is_bernstein() {
        let knots = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        for &u in &[0.0, 0.2, 0.5, 0.9, 1.0] {
            let span = find_span(&knots, 3, 4, u);
            assert_eq!(span, 3);
            let mut d = [0.0; 12];
            basis_derivatives(&knots, 3, span, u, 2, &mut d);
            let s = 1.0 - u;
            let b = [s * s * s, 3.0 * u * s * s, 3.0 * u * u * s, u * u * u];
            let db = [-3.0 * s * s, 3.0 * s * s - 6.0 * u * s, 6.0 * u * s - 3.0 * u * u, 3.0 * u * u];
            let ddb = [6.0 * s, -12.0 * s + 6.0 * u, 6.0 * s - 12.0 * u, 6.0 * u];
            let mut n = [0.0; 4];
            basis_functions(&knots, 3, span, u, &mut n);
            for j in 0..4 {
                assert!((n[j] - b[j]).abs() < 1e-15 && (d[j] - b[j]).abs() < 1e-15);
                assert!((d[4 + j] - db[j]).abs() < 1e-13, "u {u} j {j}");
                assert!((d[8 + j] - ddb[j]).abs() < 1e-12, "u {u} j {j}");
            }
        }
    }

    /// The Piegl–Tiller example 2.3: U = {0,0,0,1,2,3,4,4,5,5,5}, p = 2, u = 5/2 gives span 4 and
    /// N_{2,2} = 1/8, N_{3,2} = 6/8, N_{4,2} = 1/8.
    #[test]
    fn nurbs_book_example() {
        let knots = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 4.0, 5.0, 5.0, 5.0];
        let span = find_span(&knots, 2, 8, 2.5);
        assert_eq!(span, 4);
        let mut n = [0.0; 3];
        basis_functions(&knots, 2, span, 2.5, &mut n);
        assert!((n[0] - 0.125).abs() < 1e-15 && (n[1] - 0.75).abs() < 1e-15 && (n[2] - 0.125).abs() < 1e-15);
        assert_eq!(find_span(&knots, 2, 8, 5.0), 7);
        assert_eq!(find_span(&knots, 2, 8, 0.0), 2);
    }
}
