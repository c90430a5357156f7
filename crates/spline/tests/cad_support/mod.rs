//! Test shapes for the CAD export tests, with volumes known independently of jawcad's code.
//!
//! - [`cube`]: a 10 mm cube of six Bézier patches of any degree on an integer lattice (exact shared
//!   boundaries), volume 1000 mm³ exactly while undeformed;
//! - [`warped_cube`]: the degree-5 cube with every control point moved by one smooth map, so that
//!   shared boundary control points stay shared; its volume comes from [`bezier_volume`] (Gauss
//!   quadrature of the divergence theorem over test-local Bernstein evaluation);
//! - [`cylinder`]: radius 4 mm, height 7 mm, four rational biquadratic × linear side patches (quarter
//!   circles) and two rational biquadratic caps bounded by four quarter circles; volume πr²h exactly.
#![allow(dead_code)]

use jawcad_core::{Point3, Vector3};
use jawcad_spline::NurbsSurface;

/// Side of the test cube (mm).
pub const CUBE_MM: f64 = 10.0;
/// Cylinder radius (mm).
pub const CYL_R: f64 = 4.0;
/// Cylinder height (mm).
pub const CYL_H: f64 = 7.0;

/// The six faces of the cube `[0, 10]³` (plus `offset`) as Bézier patches of degree `n` with control
/// points on the lattice of step `10 / n`, each with `S_u × S_v` pointing out of the cube.
pub fn cube_nets(n: usize) -> Vec<Vec<Point3>> {
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    let o = Vector3::zeros();
    let faces: [(Vector3, Vector3, Vector3); 6] = [
        (o, z, y),           // x = 0, normal −x
        (x * CUBE_MM, y, z), // x = 10, normal +x
        (o, x, z),           // y = 0, normal −y
        (y * CUBE_MM, z, x), // y = 10, normal +y
        (o, y, x),           // z = 0, normal −z
        (z * CUBE_MM, x, y), // z = 10, normal +z
    ];
    let step = CUBE_MM / n as f64;
    faces
        .iter()
        .map(|(c, eu, ev)| {
            let mut net = Vec::new();
            for i in 0..=n {
                for j in 0..=n {
                    net.push(Point3::from(c + eu * (i as f64 * step) + ev * (j as f64 * step)));
                }
            }
            net
        })
        .collect()
}

/// The cube as NURBS patches of degree `n`, moved by `offset`.
pub fn cube(n: usize, offset: Vector3) -> Vec<NurbsSurface> {
    cube_nets(n)
        .into_iter()
        .map(|net| NurbsSurface::bezier((n, n), net.into_iter().map(|p| p + offset).collect()).unwrap())
        .collect()
}

/// The smooth map applied to every control point of the warped cube (a diffeomorphism: its
/// displacement's derivative is below 0.25 everywhere).
pub fn warp(p: Point3) -> Point3 {
    Point3::new(
        p.x + 0.6 * (0.3 * p.y + 0.2 * p.z).sin() + 0.01 * p.x * p.x,
        p.y + 0.5 * (0.25 * p.z + 0.1 * p.x).sin() - 0.008 * p.y * p.z,
        p.z + 0.7 * (0.35 * p.x + 0.15 * p.y).cos(),
    )
}

/// Control nets of the warped degree-5 cube.
pub fn warped_nets() -> Vec<Vec<Point3>> {
    cube_nets(5).into_iter().map(|net| net.into_iter().map(warp).collect()).collect()
}

/// The warped degree-5 cube as NURBS patches, moved by `offset`.
pub fn warped_cube(offset: Vector3) -> Vec<NurbsSurface> {
    warped_nets()
        .into_iter()
        .map(|net| NurbsSurface::bezier((5, 5), net.into_iter().map(|p| p + offset).collect()).unwrap())
        .collect()
}

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Bernstein polynomial `B_{i,n}(t)` and its derivative, in closed form.
fn bernstein(n: usize, i: usize, t: f64) -> (f64, f64) {
    let b = |n: usize, i: usize| -> f64 {
        if i > n {
            0.0
        } else {
            binom(n, i) * t.powi(i as i32) * (1.0 - t).powi((n - i) as i32)
        }
    };
    let d =
        if n == 0 { 0.0 } else { n as f64 * ((if i == 0 { 0.0 } else { b(n - 1, i - 1) }) - b(n - 1, i)) };
    (b(n, i), d)
}

/// Gauss–Legendre, 8 points on [-1, 1] (Abramowitz & Stegun, table 25.4, rounded to the nearest
/// `f64`; `numpy.polynomial.legendre.leggauss(8)` prints the same values): exact to degree 15.
const GL8: [(f64, f64); 4] = [
    (0.18343464249564978, 0.36268378337836166),
    (0.525532409916329, 0.3137066458778869),
    (0.7966664774136267, 0.22238103445337443),
    (0.9602898564975362, 0.10122853629037706),
];

/// `⅓ Σ ∫∫ S · (S_u × S_v) du dv` over polynomial Bézier patches of degree `n ≤ 5` given by their
/// control nets (row-major, u slow): the enclosed volume when the patches close and point outwards.
/// The integrand has degree `3n − 1 ≤ 14` per variable, so 8-point Gauss–Legendre is exact.
pub fn bezier_volume(nets: &[Vec<Point3>], n: usize) -> f64 {
    let nodes: Vec<(f64, f64)> =
        GL8.iter().flat_map(|&(x, w)| [(0.5 * (1.0 - x), 0.5 * w), (0.5 * (1.0 + x), 0.5 * w)]).collect();
    let mut total = 0.0;
    for net in nets {
        for &(u, wu) in &nodes {
            for &(v, wv) in &nodes {
                let (mut s, mut su, mut sv) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
                for i in 0..=n {
                    let (bu, dbu) = bernstein(n, i, u);
                    for j in 0..=n {
                        let (bv, dbv) = bernstein(n, j, v);
                        let p = net[i * (n + 1) + j].coords;
                        s += p * (bu * bv);
                        su += p * (dbu * bv);
                        sv += p * (bu * dbv);
                    }
                }
                total += wu * wv * s.dot(&su.cross(&sv));
            }
        }
    }
    total / 3.0
}

/// Bézier point of a net of degree `n` at `(u, v)`, in closed form.
pub fn bezier_point(net: &[Point3], n: usize, u: f64, v: f64) -> Point3 {
    let mut s = Vector3::zeros();
    for i in 0..=n {
        for j in 0..=n {
            s += net[i * (n + 1) + j].coords * (bernstein(n, i, u).0 * bernstein(n, j, v).0);
        }
    }
    Point3::from(s)
}

/// The cylinder `x² + y² ≤ 4², 0 ≤ z ≤ 7` (plus `offset`) as six rational patches with outward
/// `S_u × S_v`: four sides of degree (2, 1) over quarter circles starting at 45°, and two caps of
/// degree (2, 2) bounded by the same four quarter circles (corner weights 1, edge weights 1/√2, centre
/// weight 1/2).
pub fn cylinder(offset: Vector3) -> Vec<NurbsSurface> {
    let (r, h) = (CYL_R, CYL_H);
    let s2 = std::f64::consts::SQRT_2;
    let w_mid = 1.0 / s2;
    let knots2 = vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let knots1 = vec![0.0, 0.0, 1.0, 1.0];
    // Points of the cap's 3×3 net over the square [-1, 1]² (corner (a, b) with a, b ∈ {-1, 0, 1}).
    let cap_point = |a: i32, b: i32, z: f64| -> (Point3, f64) {
        let (a, b) = (a as f64, b as f64);
        if a != 0.0 && b != 0.0 {
            (Point3::new(r / s2 * a, r / s2 * b, z), 1.0)
        } else if a == 0.0 && b == 0.0 {
            (Point3::new(0.0, 0.0, z), 0.5)
        } else {
            (Point3::new(r * s2 * a, r * s2 * b, z), w_mid)
        }
    };
    let mut out = Vec::new();
    // Sides: arc k from (a, b) corner to the next counter-clockwise corner.
    let corners = [(1, 1), (-1, 1), (-1, -1), (1, -1)];
    for k in 0..4 {
        let (a0, b0) = corners[k];
        let (a1, b1) = corners[(k + 1) % 4];
        let (am, bm) = ((a0 + a1) / 2, (b0 + b1) / 2);
        let mut cp = Vec::new();
        let mut w = Vec::new();
        for (a, b) in [(a0, b0), (am, bm), (a1, b1)] {
            for z in [0.0, h] {
                let (p, wt) = cap_point(a, b, z);
                cp.push(p + offset);
                w.push(wt);
            }
        }
        out.push(NurbsSurface::new(2, 1, knots2.clone(), knots1.clone(), 3, 2, cp, w).unwrap());
    }
    // Caps: top with u along x, v along y (normal +z); bottom with u along y, v along x (−z).
    for (z, swap) in [(h, false), (0.0, true)] {
        let mut cp = Vec::new();
        let mut w = Vec::new();
        for i in -1..=1 {
            for j in -1..=1 {
                let (p, wt) = if swap { cap_point(j, i, z) } else { cap_point(i, j, z) };
                cp.push(p + offset);
                w.push(wt);
            }
        }
        out.push(NurbsSurface::new(2, 2, knots2.clone(), knots2.clone(), 3, 3, cp, w).unwrap());
    }
    out
}

/// Reverses every patch's u direction (flips `S_u × S_v`): the inward version of a shell.
pub fn reversed_u(patches: &[NurbsSurface]) -> Vec<NurbsSurface> {
    patches
        .iter()
        .map(|s| {
            let (nu, nv) = (s.count_u(), s.count_v());
            let mut cp = Vec::new();
            let mut w = Vec::new();
            for i in (0..nu).rev() {
                for j in 0..nv {
                    cp.push(s.control_point(i, j));
                    w.push(s.weights()[i * nv + j]);
                }
            }
            let (a, b) = (s.knots_u()[0], *s.knots_u().last().unwrap());
            let ku: Vec<f64> = s.knots_u().iter().rev().map(|k| a + b - k).collect();
            let (p, q) = s.degrees();
            NurbsSurface::new(p, q, ku, s.knots_v().to_vec(), nu, nv, cp, w).unwrap()
        })
        .collect()
}

/// Clamped knot vector of degree `p` for `count` control points with uniform interior knots on
/// `[0, 1]`.
pub fn clamped_uniform(count: usize, p: usize) -> Vec<f64> {
    let spans = count - p;
    let mut k = vec![0.0; p + 1];
    k.extend((1..spans).map(|i| i as f64 / spans as f64));
    k.extend(std::iter::repeat_n(1.0, p + 1));
    k
}

/// Control nets (row-major, u slow, `count × count`) of the cube's six faces as B-splines of degree
/// `p` on [`clamped_uniform`] knots, control points at the Greville abscissae (so the undeformed
/// patches are the flat faces), then moved by [`warp`]. Shared boundaries are computed by the same
/// arithmetic on every face, so they agree bit for bit.
pub fn warped_bspline_nets(count: usize, p: usize) -> Vec<Vec<Point3>> {
    let knots = clamped_uniform(count, p);
    let grev: Vec<f64> =
        (0..count).map(|i| knots[i + 1..=i + p].iter().sum::<f64>() / p as f64 * CUBE_MM).collect();
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    let o = Vector3::zeros();
    let faces: [(Vector3, Vector3, Vector3); 6] =
        [(o, z, y), (x * CUBE_MM, y, z), (o, x, z), (y * CUBE_MM, z, x), (o, y, x), (z * CUBE_MM, x, y)];
    faces
        .iter()
        .map(|(c, eu, ev)| {
            let mut net = Vec::new();
            for i in 0..count {
                for j in 0..count {
                    net.push(warp(Point3::from(c + eu * grev[i] + ev * grev[j])));
                }
            }
            net
        })
        .collect()
}

/// The warped multi-span cube as NURBS patches.
pub fn warped_bspline_cube(count: usize, p: usize) -> Vec<NurbsSurface> {
    let k = clamped_uniform(count, p);
    warped_bspline_nets(count, p)
        .into_iter()
        .map(|net| NurbsSurface::polynomial((p, p), k.clone(), k.clone(), (count, count), net).unwrap())
        .collect()
}

/// B-spline basis `N_{i,p}(t)` and its derivative by the Cox–de Boor recursion (test-local, 0/0 = 0).
fn cox_de_boor(k: &[f64], i: usize, p: usize, t: f64) -> (f64, f64) {
    fn n(k: &[f64], i: usize, p: usize, t: f64) -> f64 {
        if p == 0 {
            return if k[i] <= t && t < k[i + 1] { 1.0 } else { 0.0 };
        }
        let a = if k[i + p] > k[i] { (t - k[i]) / (k[i + p] - k[i]) * n(k, i, p - 1, t) } else { 0.0 };
        let b = if k[i + p + 1] > k[i + 1] {
            (k[i + p + 1] - t) / (k[i + p + 1] - k[i + 1]) * n(k, i + 1, p - 1, t)
        } else {
            0.0
        };
        a + b
    }
    let d1 = if k[i + p] > k[i] { p as f64 / (k[i + p] - k[i]) * n(k, i, p - 1, t) } else { 0.0 };
    let d2 = if k[i + p + 1] > k[i + 1] {
        p as f64 / (k[i + p + 1] - k[i + 1]) * n(k, i + 1, p - 1, t)
    } else {
        0.0
    };
    (n(k, i, p, t), d1 - d2)
}

/// `⅓ Σ ∫∫ S · (S_u × S_v)` over polynomial B-spline patches (`count × count`, degree `p ≤ 5`, knots
/// `knots` in both directions) with 8-point Gauss–Legendre on every span pair: exact (degree ≤ 14).
pub fn bspline_volume(nets: &[Vec<Point3>], count: usize, p: usize, knots: &[f64]) -> f64 {
    let mut total = 0.0;
    let spans: Vec<(f64, f64)> = (p..count).map(|i| (knots[i], knots[i + 1])).filter(|s| s.1 > s.0).collect();
    let nodes = |a: f64, b: f64| -> Vec<(f64, f64)> {
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        GL8.iter().flat_map(|&(x, w)| [(m - h * x, h * w), (m + h * x, h * w)]).collect()
    };
    for net in nets {
        for &(a0, a1) in &spans {
            for &(b0, b1) in &spans {
                for &(u, wu) in &nodes(a0, a1) {
                    let bu: Vec<(f64, f64)> = (0..count).map(|i| cox_de_boor(knots, i, p, u)).collect();
                    for &(v, wv) in &nodes(b0, b1) {
                        let bv: Vec<(f64, f64)> = (0..count).map(|j| cox_de_boor(knots, j, p, v)).collect();
                        let (mut s, mut su, mut sv) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
                        for i in 0..count {
                            for j in 0..count {
                                let c = net[i * count + j].coords;
                                s += c * (bu[i].0 * bv[j].0);
                                su += c * (bu[i].1 * bv[j].0);
                                sv += c * (bu[i].0 * bv[j].1);
                            }
                        }
                        total += wu * wv * s.dot(&su.cross(&sv));
                    }
                }
            }
        }
    }
    total / 3.0
}

/// The same patches with their knots mapped affinely onto `u ∈ [u0, u1]`, `v ∈ [v0, v1]` (same
/// geometry, another parametrisation).
pub fn rescaled(patches: &[NurbsSurface], (u0, u1): (f64, f64), (v0, v1): (f64, f64)) -> Vec<NurbsSurface> {
    let map = |k: &[f64], a: f64, b: f64| -> Vec<f64> {
        let (k0, k1) = (k[0], k[k.len() - 1]);
        k.iter().map(|x| a + (x - k0) / (k1 - k0) * (b - a)).collect()
    };
    patches
        .iter()
        .map(|s| {
            let (p, q) = s.degrees();
            NurbsSurface::new(
                p,
                q,
                map(s.knots_u(), u0, u1),
                map(s.knots_v(), v0, v1),
                s.count_u(),
                s.count_v(),
                s.control_points().to_vec(),
                s.weights().to_vec(),
            )
            .unwrap()
        })
        .collect()
}
