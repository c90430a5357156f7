//! jawcad-spline against its peers: the Python `csaps` 1.3.3 package (MATLAB `csaps`) and SciPy's
//! `CubicSpline(bc_type='not-a-knot')` (MATLAB `spline`).
//!
//! The fixture `tests/data/csaps_ref.json` was written, from the repo root, by
//!
//! ```text
//! .venv/bin/python tools/reference/csaps_ref.py > crates/spline/tests/data/csaps_ref.json
//! ```
//!
//! (csaps 1.3.3, scipy 1.17.1, numpy 2.4.6). Small cases store their inputs; the large ones are
//! regenerated here by `gen`, the same IEEE-exact formula as the script's `gen`, and checked against
//! the stored sums of the inputs.

use jawcad_core::Point3;
use jawcad_spline::{
    csaps, cubic_spline, interpolate_polyline, smooth_polyline, CsapsOptions, Derivative, Parametrisation,
    SmoothOptions, SmoothScale,
};
use serde_json::Value;

/// The issue's bar for the smoothing spline: 1e-9 absolute on mm-scale data.
const CSAPS_ABS_TOL_MM: f64 = 1e-9;
/// The issue's bar for the interpolant: 1e-12 relative to the size of the reference quantity.
const INTERP_REL_TOL: f64 = 1e-12;

fn fixture() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/csaps_ref.json");
    let text = std::fs::read_to_string(path).expect("fixture present in the repo");
    serde_json::from_str(&text).expect("fixture is JSON")
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// List of rows → flat row-major.
fn rows(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(f64s).collect()
}

fn frac(v: f64) -> f64 {
    v - v.floor()
}

/// The script's `gen(kind, n)`, operation for operation.
fn gen(kind: &str, n: usize) -> (Vec<f64>, Vec<f64>) {
    const PHI: f64 = 0.6180339887498949;
    const SQ2: f64 = 0.41421356237309515;
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(3 * n);
    for i in 0..n {
        let fi = i as f64;
        let xi = if kind == "index" { (i + 1) as f64 } else { fi * 1.0 + 0.45 * frac(fi * PHI) };
        let t = (2.0 * fi) / ((n - 1) as f64) - 1.0;
        let e1 = 0.1 * (frac(fi * PHI) - 0.5);
        let e2 = 0.1 * (frac(fi * SQ2) - 0.5);
        let e3 = 0.1 * (frac(fi * (PHI + SQ2)) - 0.5);
        y.push(45.0 * t * (1.0 - 0.15 * t * t) + e1);
        y.push(60.0 * t * t - 8.0 * t * t * t * t + e2);
        y.push(5.0 * t * (1.0 - t * t) + 12.0 + e3);
        x.push(xi);
    }
    (x, y)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
}

#[test]
fn csaps_matches_python_csaps() {
    let fx = fixture();
    let cases = fx["csaps_cases"].as_array().unwrap();
    assert!(cases.len() >= 30);
    let (mut worst_fit, mut worst_at, mut worst_p) = (0.0f64, 0.0f64, 0.0f64);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let (x, y) = if let Some(kind) = c.get("gen") {
            let (x, y) = gen(kind.as_str().unwrap(), c["n"].as_u64().unwrap() as usize);
            let (xs, ys): (f64, f64) = (x.iter().sum(), y.iter().sum());
            assert!((xs - c["x_sum"].as_f64().unwrap()).abs() < 1e-6, "{name}: x regenerated");
            assert!((ys - c["y_sum"].as_f64().unwrap()).abs() < 1e-6, "{name}: y regenerated");
            (x, y)
        } else {
            (f64s(&c["x"]), rows(&c["y"]))
        };
        let opts = CsapsOptions {
            smooth: c["smooth"].as_f64(),
            weights: c["weights"].as_array().map(|_| f64s(&c["weights"])),
            scale: if c["normalized"].as_bool().unwrap() {
                SmoothScale::Normalized
            } else {
                SmoothScale::Raw
            },
        };
        let fit = csaps(&x, &y, 3, &opts).unwrap();
        let p_ref = c["p"].as_f64().unwrap();
        if x.len() > 2 || opts.smooth.is_none() {
            assert!((fit.smooth - p_ref).abs() < 1e-12, "{name}: p {} vs csaps {p_ref}", fit.smooth);
            worst_p = worst_p.max((fit.smooth - p_ref).abs());
        }
        let idx: Vec<usize> =
            c["site_index"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
        let sites: Vec<f64> = idx.iter().map(|&i| x[i]).collect();
        let got = fit.pp.eval(&sites, Derivative::Value).unwrap();
        let err = max_abs_diff(&got, &rows(&c["fitted"]));
        assert!(err < CSAPS_ABS_TOL_MM, "{name}: fitted values differ by {err:e} mm");
        let at = f64s(&c["at"]);
        let got = fit.pp.eval(&at, Derivative::Value).unwrap();
        let err2 = max_abs_diff(&got, &rows(&c["values_at"]));
        assert!(err2 < CSAPS_ABS_TOL_MM, "{name}: values at other sites differ by {err2:e} mm");
        worst_fit = worst_fit.max(err);
        worst_at = worst_at.max(err2);
    }
    println!("csaps peer: worst |fitted - csaps| = {worst_fit:e} mm, elsewhere {worst_at:e} mm, |p - p_csaps| = {worst_p:e}");
}

#[test]
fn interpolant_matches_scipy_not_a_knot() {
    let fx = fixture();
    for c in fx["interp_cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (f64s(&c["x"]), rows(&c["y"]));
        let pp = cubic_spline(&x, &y, 3).unwrap();
        let at = f64s(&c["at"]);
        for (key, deriv) in
            [("value", Derivative::Value), ("d1", Derivative::First), ("d2", Derivative::Second)]
        {
            let want = rows(&c[key]);
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
            let got = pp.eval(&at, deriv).unwrap();
            let rel = max_abs_diff(&got, &want) / scale;
            assert!(rel < INTERP_REL_TOL, "{name} {key}: relative difference {rel:e}");
        }
        // Interpolation: the data are reproduced at the sites.
        let at_sites = pp.eval(&x, Derivative::Value).unwrap();
        assert!(max_abs_diff(&at_sites, &y) < 1e-12, "{name}: does not interpolate");
    }
}

#[test]
fn interpolate_polyline_matches_scipy_against_index() {
    let fx = fixture();
    for c in fx["polyline_cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let q = c["q"].as_u64().unwrap() as usize;
        let pts: Vec<Point3> =
            rows(&c["points"]).chunks_exact(3).map(|v| Point3::new(v[0], v[1], v[2])).collect();
        let out = interpolate_polyline(&pts, q).unwrap();
        assert_eq!(out.len(), (pts.len() - 1) * (q + 1) + 1, "{name}: length");
        let got: Vec<f64> = out.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let err = max_abs_diff(&got, &rows(&c["expected"]));
        assert!(err < 1e-10, "{name}: differs from scipy by {err:e} mm");
        for (i, p) in pts.iter().enumerate() {
            assert_eq!(out[i * (q + 1)], *p, "{name}: passes through point {i}");
        }
    }
}

#[test]
fn smooth_polyline_matches_csaps_against_index() {
    // The paper's step: csaps of each coordinate against ns = 1..n, evaluated at the sites.
    let fx = fixture();
    let cases = fx["csaps_cases"].as_array().unwrap();
    for name in ["index9_auto", "index9_p0.4"] {
        let c = cases.iter().find(|c| c["name"] == name).unwrap();
        let pts: Vec<Point3> = rows(&c["y"]).chunks_exact(3).map(|v| Point3::new(v[0], v[1], v[2])).collect();
        let opts = SmoothOptions {
            smooth: c["smooth"].as_f64(),
            parametrisation: Parametrisation::Index,
            ..Default::default()
        };
        let s = smooth_polyline(&pts, &opts).unwrap();
        assert!((s.smooth - c["p"].as_f64().unwrap()).abs() < 1e-12, "{name}: p");
        let got: Vec<f64> = s.points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let err = max_abs_diff(&got, &rows(&c["fitted"]));
        assert!(err < CSAPS_ABS_TOL_MM, "{name}: {err:e} mm");
    }
}
