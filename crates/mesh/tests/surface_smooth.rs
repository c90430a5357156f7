//! Taubin smoothing against closed forms: a noisy sphere moves towards its radius and never past
//! the displacement cap; a noisy planar grid stays exactly planar; boundary vertices stay fixed.

use jawcad_core::Point3;
use jawcad_mesh::smooth::{taubin_smooth, BoundaryPolicy, TaubinOptions};
use jawcad_mesh::TriMesh;

/// Icosphere of radius `r` about the origin with `levels` 1-to-4 subdivisions (outward, closed).
fn icosphere(r: f64, levels: u32) -> TriMesh {
    jawcad_mesh::primitives::icosphere(Point3::origin(), r, levels)
}

/// Deterministic pseudo-random numbers in [-1, 1) (64-bit LCG, Knuth's constants).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// n×n-cell grid in the plane z = 0 spanning [0, n·h]², normals +z.
fn grid(n: u32, h: f64) -> TriMesh {
    jawcad_mesh::primitives::grid(n, h)
}

fn radial_error(m: &TriMesh, r: f64) -> (f64, f64) {
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for p in m.positions() {
        let e = (p.coords.norm() - r).abs();
        sum += e;
        max = max.max(e);
    }
    (sum / m.n_vertices() as f64, max)
}

#[test]
fn noisy_sphere_moves_towards_radius_and_respects_cap() {
    let r = 10.0;
    let mut m = icosphere(r, 4);
    let mut rng = Lcg(7);
    for p in m.positions_mut() {
        let s = 1.0 + 0.03 * rng.next(); // ±0.3 mm radial noise
        p.coords *= s;
    }
    let noisy = m.clone();
    let (mean0, _) = radial_error(&noisy, r);
    let cap = 0.2;
    let opts = TaubinOptions {
        iterations: 10,
        lambda: 0.5,
        mu: -0.53,
        max_displacement_mm: Some(cap),
        boundary: BoundaryPolicy::Locked,
    };
    let s = taubin_smooth(&noisy, &opts).unwrap();
    let (mean1, _) = radial_error(&s, r);
    // Noise is uniform in ±0.3 mm: mean |error| 0.15 mm. Smoothing must at least halve it.
    assert!(mean0 > 0.13 && mean0 < 0.17, "mean0 {mean0}");
    assert!(mean1 < 0.5 * mean0, "mean radial error {mean0} -> {mean1}");
    for (a, b) in noisy.positions().iter().zip(s.positions()) {
        assert!((a - b).norm() <= cap * (1.0 + 1e-12), "moved {}", (a - b).norm());
    }
    // Taubin does not shrink: the mean radius stays within 1 % of r (plain Laplacian would not).
    let mean_r: f64 = s.positions().iter().map(|p| p.coords.norm()).sum::<f64>() / s.n_vertices() as f64;
    assert!((mean_r - r).abs() < 0.01 * r, "mean radius {mean_r}");
}

#[test]
fn noisy_plane_stays_exactly_planar_and_boundary_fixed() {
    let mut m = grid(20, 1.0);
    let mut rng = Lcg(3);
    for p in m.positions_mut() {
        if p.x > 0.0 && p.x < 20.0 && p.y > 0.0 && p.y < 20.0 {
            p.x += 0.3 * rng.next();
            p.y += 0.3 * rng.next();
        }
    }
    let before = m.clone();
    let opts = TaubinOptions { iterations: 20, ..TaubinOptions::default() };
    let s = taubin_smooth(&before, &opts).unwrap();
    let mut moved = 0;
    for (a, b) in before.positions().iter().zip(s.positions()) {
        assert_eq!(b.z, 0.0);
        let on_boundary = a.x == 0.0 || a.x == 20.0 || a.y == 0.0 || a.y == 20.0;
        if on_boundary {
            assert_eq!(a, b);
        } else if (a - b).norm() > 1e-3 {
            moved += 1;
        }
    }
    assert!(moved > 300, "only {moved} interior vertices moved");
    // Jitter smoothed out: vertices approach the regular grid (distance to nearest lattice point).
    let dev = |m: &TriMesh| -> f64 {
        m.positions().iter().map(|p| (p.x - p.x.round()).hypot(p.y - p.y.round())).sum::<f64>()
    };
    assert!(dev(&s) < 0.5 * dev(&before), "{} -> {}", dev(&before), dev(&s));
}

#[test]
fn preserve_keeps_straight_boundary_run_on_its_line() {
    let mut m = grid(10, 1.0);
    let mut rng = Lcg(11);
    for p in m.positions_mut() {
        if p.y == 0.0 && p.x > 0.0 && p.x < 10.0 {
            p.x += 0.3 * rng.next();
        }
    }
    let opts =
        TaubinOptions { iterations: 5, boundary: BoundaryPolicy::Preserve, ..TaubinOptions::default() };
    let s = taubin_smooth(&m, &opts).unwrap();
    for (a, b) in m.positions().iter().zip(s.positions()) {
        // Corners are rounded by boundary smoothing; the straight run between them must stay put.
        if a.y == 0.0 && a.x > 0.5 && a.x < 9.5 {
            assert_eq!(b.y, 0.0, "boundary vertex left the boundary line");
        }
    }
    assert_ne!(s.positions(), m.positions());
}

#[test]
fn invalid_factors_are_errors() {
    let m = grid(2, 1.0);
    let bad = TaubinOptions { mu: -0.4, ..TaubinOptions::default() };
    assert!(taubin_smooth(&m, &bad).is_err());
    let bad = TaubinOptions { lambda: f64::NAN, ..TaubinOptions::default() };
    assert!(taubin_smooth(&m, &bad).is_err());
    let bad = TaubinOptions { max_displacement_mm: Some(-1.0), ..TaubinOptions::default() };
    assert!(taubin_smooth(&m, &bad).is_err());
}
