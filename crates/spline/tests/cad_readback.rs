//! Read-back of jawcad's STEP and IGES export with an independent reader: gmsh from PyPI (it embeds
//! OpenCASCADE), through `tools/reference/gmsh_readback.py`, installed into `.venv` from
//! `tools/reference/requirements.txt` (gmsh 4.15.2). Without `.venv/bin/python` or its gmsh (a user's
//! clone) the tests print why and pass without checking; under `CI` (which installs both) they fail.
//!
//! Every file must come back as one closed volume per body, with OpenCASCADE's volume
//! (`occ.getMass`) within 1e-6 relative of an independent value (1000 mm³ for the cube, πr²h for the
//! cylinder, test-local Gauss quadrature of the divergence theorem for the warped degree-5 cube) and
//! every surface, sampled by gmsh at the same parameters, within 1e-6 mm of jawcad's own evaluation
//! (`NurbsSurface::point`).

mod cad_support;

use cad_support::*;
use jawcad_core::Vector3;
use jawcad_spline::{
    sew_patches, write_iges, write_step, Body, IgesOptions, NurbsSurface, SewOptions, StepOptions, StepSchema,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Sample parameters, relative to each surface's parameter rectangle (corners, edges and inside).
const SAMPLES: [[f64; 2]; 7] =
    [[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [0.13, 0.71], [0.9, 0.35], [0.0, 0.6], [0.42, 1.0]];

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The venv's Python when it can import gmsh; otherwise prints why and returns `None` (a user's
/// clone), or fails when `CI` is set (CI installs gmsh, so a missing one is a broken set-up there).
fn gmsh_python() -> Option<PathBuf> {
    let py = repo_root().join(".venv/bin/python");
    let why = if !py.exists() {
        format!("{} is missing (install it from tools/reference/requirements.txt)", py.display())
    } else {
        match Command::new(&py).args(["-c", "import gmsh"]).output() {
            Ok(o) if o.status.success() => return Some(py),
            Ok(o) => format!(
                "gmsh does not import in .venv ({}); pip install -r tools/reference/requirements.txt",
                String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("")
            ),
            Err(e) => format!("cannot run {}: {e}", py.display()),
        }
    };
    if std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0") {
        panic!("cad_readback: {why}; CI must provide gmsh");
    }
    eprintln!("SKIP cad_readback: {why}");
    None
}

/// The files' folder: a fresh temporary one (removed afterwards), or `$JAWCAD_CAD_READBACK_KEEP/tag`
/// (kept, to look at the files).
struct TempDir(PathBuf, bool);

impl TempDir {
    fn new(tag: &str) -> Self {
        let keep = std::env::var_os("JAWCAD_CAD_READBACK_KEEP").map(PathBuf::from);
        let d = match &keep {
            Some(k) => k.join(tag),
            None => std::env::temp_dir().join(format!("jawcad-cad-readback-{}-{tag}", std::process::id())),
        };
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d, keep.is_some())
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !self.1 {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn readback(py: &Path, file: &Path) -> Value {
    let script = repo_root().join("tools/reference/gmsh_readback.py");
    let samples = serde_json::to_string(&SAMPLES).unwrap();
    let out = Command::new(py).arg(&script).arg(file).args(["--samples", &samples]).output().unwrap();
    assert!(out.status.success(), "gmsh_readback.py failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn body(name: &str, material: &str, patches: Vec<NurbsSurface>) -> Body {
    let shell = sew_patches(patches, &SewOptions::default()).unwrap();
    Body { name: name.into(), material: Some(material.into()), shell }
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Checks one read-back: one closed volume per body with the expected volume, every face sampled
/// within 1e-6 mm. Returns the largest sample deviation (mm) and relative volume error.
fn check(json: &Value, bodies: &[Body], volumes: &[f64], what: &str) -> (f64, f64) {
    assert!(json.get("import_error").is_none(), "{what}: import failed: {}", json["import_error"]);
    assert!(json["errors"].as_array().unwrap().is_empty(), "{what}: gmsh errors {}", json["errors"]);
    assert!(json["warnings"].as_array().unwrap().is_empty(), "{what}: gmsh warnings {}", json["warnings"]);
    assert_eq!(
        json["entities"]["3"].as_u64().unwrap() as usize,
        bodies.len(),
        "{what}: volumes {}",
        json["entities"]
    );
    let nfaces: usize = bodies.iter().map(|b| b.shell.faces().len()).sum();
    assert_eq!(json["entities"]["2"].as_u64().unwrap() as usize, nfaces, "{what}: surfaces");
    let gvols = json["volumes"].as_array().unwrap();
    let mut worst_vol = 0.0f64;
    for (k, (b, &v)) in bodies.iter().zip(volumes).enumerate() {
        // Volumes come back in body order.
        let g = &gvols[k];
        assert!(g["closed"].as_bool().unwrap(), "{what}: volume {k} ({}) is not closed", b.name);
        let name = g["name"].as_str().unwrap_or("");
        assert!(name.ends_with(&b.name), "{what}: volume {k} is named '{name}', expected '{}'", b.name);
        let rel = (f(&g["volume"]) - v).abs() / v;
        assert!(rel <= 1e-6, "{what}: body {} volume {} vs {v} (rel {rel:e})", b.name, g["volume"]);
        worst_vol = worst_vol.max(rel);
        assert_eq!(
            g["surfaces"].as_array().unwrap().len(),
            b.shell.faces().len(),
            "{what}: faces of {}",
            b.name
        );
        // Bounding box: inside the control points' box (convex hull property) padded by 1 µm, and
        // containing the vertices.
        let bb: Vec<f64> = g["bbox"].as_array().unwrap().iter().map(f).collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for face in b.shell.faces() {
            for p in face.surface().control_points() {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        for k in 0..3 {
            assert!(
                bb[k] >= lo[k] - 1e-3 && bb[k + 3] <= hi[k] + 1e-3,
                "{what}: bbox {bb:?} vs {lo:?} {hi:?}"
            );
            for v in b.shell.vertices() {
                let c = v.point()[k];
                assert!(bb[k] <= c && c <= bb[k + 3], "{what}: bbox {bb:?} misses vertex {:?}", v.point());
            }
        }
    }
    // Every face of ours matches one gmsh surface at all samples.
    let gsurf = json["surfaces"].as_array().unwrap();
    let mut used = vec![false; gsurf.len()];
    let mut worst = 0.0f64;
    for b in bodies {
        for (fi, face) in b.shell.faces().iter().enumerate() {
            let s = face.surface();
            let ((u0, u1), (v0, v1)) = s.domain();
            let ours: Vec<_> =
                SAMPLES.iter().map(|&[a, c]| s.point(u0 + a * (u1 - u0), v0 + c * (v1 - v0))).collect();
            let mut best = (f64::INFINITY, usize::MAX);
            for (gi, g) in gsurf.iter().enumerate() {
                let pts = g["points"].as_array().unwrap();
                let d = ours
                    .iter()
                    .zip(pts)
                    .map(|(p, q)| {
                        let q = q.as_array().unwrap();
                        ((p.x - f(&q[0])).powi(2) + (p.y - f(&q[1])).powi(2) + (p.z - f(&q[2])).powi(2))
                            .sqrt()
                    })
                    .fold(0.0f64, f64::max);
                if d < best.0 && !used[gi] {
                    best = (d, gi);
                }
            }
            assert!(
                best.0 <= 1e-6,
                "{what}: body {} face {fi}: nearest gmsh surface differs by {} mm",
                b.name,
                best.0
            );
            // Same parametrisation: gmsh's bounds are our domain.
            let bd = &gsurf[best.1]["bounds"];
            let theirs = [f(&bd[0][0]), f(&bd[1][0]), f(&bd[0][1]), f(&bd[1][1])];
            for (a, c) in theirs.iter().zip([u0, u1, v0, v1]) {
                assert!((a - c).abs() <= 1e-9, "{what}: body {} face {fi}: gmsh bounds {bd} vs ours", b.name);
            }
            used[best.1] = true;
            worst = worst.max(best.0);
        }
    }
    (worst, worst_vol)
}

fn step_opts() -> StepOptions {
    StepOptions { timestamp: "2026-12-14T00:00:00".into(), ..Default::default() }
}

fn iges_opts() -> IgesOptions {
    IgesOptions { timestamp: "2026-12-14T00:00:00".into(), ..Default::default() }
}

/// Writes STEP (AP214 and AP242) and IGES, reads each back and checks it.
fn roundtrip(tag: &str, bodies: &[Body], volumes: &[f64]) {
    let Some(py) = gmsh_python() else { return };
    let dir = TempDir::new(tag);
    let files = [
        ("ap214.step", write_step(bodies, &step_opts()).unwrap()),
        (
            "ap242.step",
            write_step(bodies, &StepOptions { schema: StepSchema::Ap242, ..step_opts() }).unwrap(),
        ),
        ("model.igs", write_iges(bodies, &iges_opts()).unwrap()),
    ];
    for (name, text) in files {
        let path = dir.0.join(name);
        std::fs::write(&path, text).unwrap();
        let json = readback(&py, &path);
        let (dev, vol) = check(&json, bodies, volumes, &format!("{tag}/{name}"));
        let names: Vec<&str> =
            json["volumes"].as_array().unwrap().iter().map(|v| v["name"].as_str().unwrap_or("")).collect();
        println!(
            "{tag}/{name}: gmsh {} volumes {:?} max sample deviation {dev:.2e} mm, max volume error {vol:.2e} rel, names {names:?}, {} warnings",
            json["gmsh"],
            json["volumes"].as_array().unwrap().iter().map(|v| f(&v["volume"])).collect::<Vec<_>>(),
            json["warnings"].as_array().unwrap().len()
        );
    }
}

#[test]
fn bilinear_cube_reads_back_as_a_closed_1000_mm3_solid() {
    // Knots on u ∈ [2, 5], v ∈ [-1, 3]: the readers must keep the parametrisation.
    let bodies =
        [body("cube", "test material", rescaled(&cube(1, Vector3::zeros()), (2.0, 5.0), (-1.0, 3.0)))];
    roundtrip("cube", &bodies, &[1000.0]);
}

#[test]
fn warped_degree_5_cube_reads_back_with_its_quadrature_volume() {
    let v = bezier_volume(&warped_nets(), 5);
    // The warp grows the cube: a sanity bound on the independent value itself.
    assert!(v > 1000.0 && v < 1400.0, "{v}");
    let bodies = [body("warped", "cortical bone", warped_cube(Vector3::zeros()))];
    let ours = bodies[0].shell.volume_mm3();
    assert!((ours - v).abs() <= 1e-9 * v, "sewing's signed volume {ours} vs quadrature {v}");
    roundtrip("warped", &bodies, &[v]);
}

#[test]
fn multi_span_degree_5_cube_reads_back_with_its_quadrature_volume() {
    // 9 × 9 control points of degree 5: 4 knot spans per direction (interior knots 1/4, 1/2, 3/4).
    let (count, p) = (9, 5);
    let v = bspline_volume(&warped_bspline_nets(count, p), count, p, &clamped_uniform(count, p));
    assert!(v > 1000.0 && v < 1400.0, "{v}");
    let bodies = [body("multispan", "cortical bone", warped_bspline_cube(count, p))];
    let ours = bodies[0].shell.volume_mm3();
    assert!((ours - v).abs() <= 1e-9 * v, "sewing's signed volume {ours} vs quadrature {v}");
    roundtrip("multispan", &bodies, &[v]);
}

#[test]
fn rational_cylinder_reads_back_with_volume_pi_r2_h() {
    let v = std::f64::consts::PI * CYL_R * CYL_R * CYL_H;
    let bodies = [body("cylinder", "titanium", cylinder(Vector3::zeros()))];
    assert!(bodies[0].shell.faces().iter().all(|f| f.surface().is_rational()));
    roundtrip("cylinder", &bodies, &[v]);
}

#[test]
fn three_bodies_in_one_file_read_back_as_three_solids() {
    let vw = bezier_volume(&warped_nets(), 5);
    let vc = std::f64::consts::PI * CYL_R * CYL_R * CYL_H;
    let bodies = [
        body("cortical", "cortical bone", warped_cube(Vector3::zeros())),
        body("spongiosa", "cancellous bone", cube(1, Vector3::new(20.0, 0.0, 0.0))),
        body("tooth_36", "enamel", cylinder(Vector3::new(0.0, 25.0, 0.0))),
    ];
    roundtrip("layers", &bodies, &[vw, 1000.0, vc]);
}

#[test]
fn inward_patches_are_flipped_and_read_back_outward() {
    let shell = sew_patches(reversed_u(&cube(5, Vector3::zeros())), &SewOptions::default()).unwrap();
    assert!(shell.report().flipped);
    assert!((shell.report().signed_volume_mm3 + 1000.0).abs() < 1e-9);
    let bodies = [Body { name: "inward".into(), material: None, shell }];
    roundtrip("inward", &bodies, &[1000.0]);
}
