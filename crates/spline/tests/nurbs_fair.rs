//! The thin-plate energy matrix against closed-form integrals. Control values of polynomials on
//! arbitrary knots come from Marsden's identity (de Boor, *A Practical Guide to Splines*, IX (36)):
//! `t^k = Σ_i c_i N_{i,p}(t)` with `c_i = σ_k(t_{i+1}, …, t_{i+p}) / C(p, k)` (σ_k the elementary
//! symmetric polynomial), so the surfaces below are known functions whose energies integrate by hand.

use jawcad_core::Point3;
use jawcad_spline::nurbs::{curve_bending_energy, surface_thin_plate_energy, thin_plate_energy};
use jawcad_spline::{NurbsCurve, NurbsSurface};

/// Control values of `t^k` in the degree-`p` B-spline basis on `knots` (Marsden's identity).
fn marsden(knots: &[f64], p: usize, k: usize) -> Vec<f64> {
    let n = knots.len() - p - 1;
    let binom = |a: usize, b: usize| (0..b).fold(1.0, |acc, i| acc * (a - i) as f64 / (i + 1) as f64);
    (0..n)
        .map(|i| {
            // σ_k of knots[i+1..=i+p] by the recurrence on e_j.
            let mut e = vec![0.0; p + 1];
            e[0] = 1.0;
            for &t in &knots[i + 1..=i + p] {
                for j in (1..=p).rev() {
                    e[j] += e[j - 1] * t;
                }
            }
            e[k] / binom(p, k)
        })
        .collect()
}

fn quad_form(e: &[f64], c: &[f64]) -> f64 {
    let n = c.len();
    let mut s = 0.0;
    for i in 0..n {
        for j in 0..n {
            s += c[i] * e[i * n + j] * c[j];
        }
    }
    s
}

/// f(u, v) = u³v² + uv on [0, 2] × [−1, 1], bicubic on non-uniform knots.
#[test]
fn energy_of_u3v2_plus_uv() {
    let ku = vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.7, 1.5, 2.0, 2.0, 2.0, 2.0];
    let kv = vec![-1.0, -1.0, -1.0, -1.0, -0.2, 0.1, 0.1, 1.0, 1.0, 1.0, 1.0];
    let (p, q) = (3, 3);
    let (mu3, mu1) = (marsden(&ku, p, 3), marsden(&ku, p, 1));
    let (mv2, mv1) = (marsden(&kv, q, 2), marsden(&kv, q, 1));
    let (nu, nv) = (mu3.len(), mv2.len());
    let c: Vec<f64> = (0..nu)
        .flat_map(|i| (0..nv).map(move |j| (i, j)))
        .map(|(i, j)| mu3[i] * mv2[j] + mu1[i] * mv1[j])
        .collect();
    // The control values reproduce the function (checks the Marsden coefficients, not the energy).
    let ctrl: Vec<Point3> = c.iter().map(|&z| Point3::new(0.0, 0.0, z)).collect();
    let s = NurbsSurface::polynomial((p, q), ku.clone(), kv.clone(), (nu, nv), ctrl).unwrap();
    for (u, v) in [(0.1, -0.9), (1.3, 0.1), (2.0, 1.0), (0.7, 0.55)] {
        let z = s.point(u, v).z;
        assert!((z - (u * u * u * v * v + u * v)).abs() < 1e-13, "({u}, {v})");
    }
    // f_uu = 6uv², f_uv = 6u²v + 1, f_vv = 2u³:
    // ∫∫ 36u²v⁴ + 2(36u⁴v² + 12u²v + 1) + 4u⁶ = 36·(8/3)(2/5) + 72·(32/5)(2/3) + 0 + 2·2·2 + 4·(128/7)·2.
    let exact =
        36.0 * (8.0 / 3.0) * (2.0 / 5.0) + 72.0 * (32.0 / 5.0) * (2.0 / 3.0) + 8.0 + 8.0 * 128.0 / 7.0;
    let e = thin_plate_energy(&ku, p, &kv, q);
    assert_eq!(e.len(), (nu * nv) * (nu * nv));
    let got = quad_form(&e, &c);
    assert!((got - exact).abs() < 1e-11 * exact, "{got} vs {exact}");
    // Symmetric.
    let n = nu * nv;
    for i in 0..n {
        for j in 0..n {
            assert!((e[i * n + j] - e[j * n + i]).abs() <= 1e-14 * (1.0 + e[i * n + j].abs()));
        }
    }
    // The matrix-free energy of the surface agrees.
    let direct = surface_thin_plate_energy(&s).unwrap();
    assert!((direct - exact).abs() < 1e-11 * exact);
}

/// f(u, v) = u² v on [0, 1]² as a Bézier patch of degree (2, 1): energy ∫∫ 4v² + 2·4u² = 4/3 + 8/3 = 4.
#[test]
fn energy_of_u2v_bezier() {
    let ku = vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let kv = vec![0.0, 0.0, 1.0, 1.0];
    let mut c = vec![0.0; 6];
    c[2 * 2 + 1] = 1.0;
    let e = thin_plate_energy(&ku, 2, &kv, 1);
    assert!((quad_form(&e, &c) - 4.0).abs() < 1e-14);
    // Affine functions have zero energy: E·(a + b u + c v) = 0.
    let aff: Vec<f64> =
        (0..3).flat_map(|i| (0..2).map(move |j| 1.0 + 2.0 * i as f64 / 2.0 - 3.0 * j as f64)).collect();
    for r in 0..6 {
        let row: f64 = (0..6).map(|k| e[r * 6 + k] * aff[k]).sum();
        assert!(row.abs() < 1e-13);
    }
}

#[test]
fn invalid_knots_give_empty() {
    assert!(thin_plate_energy(&[0.0, 1.0, 0.5, 1.0], 1, &[0.0, 0.0, 1.0, 1.0], 1).is_empty());
    assert!(thin_plate_energy(&[0.0, 1.0], 1, &[0.0, 0.0, 1.0, 1.0], 1).is_empty());
}

#[test]
fn curve_bending_energy_closed_form() {
    // C(t) = (t³, t², 0) on [−1, 2], quintic on uneven knots: ∫ 36t² + 4 = 12·(8 + 1) + 12 = 120.
    let k = vec![-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.2, 0.9, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0];
    let (x, y) = (marsden(&k, 5, 3), marsden(&k, 5, 2));
    let ctrl = x.iter().zip(&y).map(|(&a, &b)| Point3::new(a, b, 0.0)).collect();
    let c = NurbsCurve::polynomial(5, k, ctrl).unwrap();
    assert!((c.point(1.5).x - 3.375).abs() < 1e-13);
    let e = curve_bending_energy(&c).unwrap();
    assert!((e - 120.0).abs() < 1e-11, "{e}");
}
