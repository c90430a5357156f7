//! Sewing NURBS patches into closed shells, and the structure and determinism of the STEP and IGES
//! text. Expected numbers are closed forms: a cube's and a cylinder's topology (8 vertices, 12
//! edges, 6 faces, Euler characteristic 2), volumes 1000 mm³ and πr²h, and the entity counts they
//! imply.

mod cad_support;

use cad_support::*;
use jawcad_core::{Point3, Provenance, Vector3};
use jawcad_spline::{
    sew_patches, write_iges, write_step, Body, IgesOptions, NurbsSurface, OrientationPolicy, SewOptions,
    SplineError, StepOptions, StepSchema,
};

fn sew(patches: Vec<NurbsSurface>) -> Result<jawcad_spline::Shell, SplineError> {
    sew_patches(patches, &SewOptions::default())
}

fn brep_message(r: Result<jawcad_spline::Shell, SplineError>) -> String {
    match r {
        Err(SplineError::InvalidBrep(m)) => m,
        other => panic!("expected InvalidBrep, got {other:?}"),
    }
}

/// Moves control point `(i, j)` of `patch` by `d`.
fn moved(
    mut patches: Vec<NurbsSurface>,
    patch: usize,
    (i, j): (usize, usize),
    d: Vector3,
) -> Vec<NurbsSurface> {
    let s = &patches[patch];
    let mut cp = s.control_points().to_vec();
    cp[i * s.count_v() + j] += d;
    let (p, q) = s.degrees();
    patches[patch] = NurbsSurface::new(
        p,
        q,
        s.knots_u().to_vec(),
        s.knots_v().to_vec(),
        s.count_u(),
        s.count_v(),
        cp,
        s.weights().to_vec(),
    )
    .unwrap();
    patches
}

#[test]
fn cube_sews_into_8_vertices_12_edges_6_faces() {
    // Mixed parametrisations: three faces on other knot ranges still share their edges.
    let mut patches = cube(1, Vector3::zeros());
    let other = rescaled(&patches[..3], (2.0, 5.0), (-1.0, 3.0));
    patches.splice(..3, other);
    let shell = sew(patches).unwrap();
    let r = shell.report();
    assert_eq!((r.vertices, r.edges, r.faces), (8, 12, 6));
    assert_eq!((r.euler_characteristic, r.genus), (2, 0));
    assert!(!r.flipped);
    assert!((r.signed_volume_mm3 - 1000.0).abs() < 1e-10, "{}", r.signed_volume_mm3);
    assert_eq!(r.max_edge_gap_mm, 0.0);
    // Every edge: two uses, opposite directions, different faces; every face loop closes.
    for e in shell.edges() {
        let [a, b] = e.uses();
        assert!(a.forward && !b.forward && a.face != b.face);
    }
    for f in shell.faces() {
        let lp = f.outer_loop();
        for k in 0..4 {
            let (e0, e1) = (&shell.edges()[lp[k].edge], &shell.edges()[lp[(k + 1) % 4].edge]);
            let end = if lp[k].forward { e0.end() } else { e0.start() };
            let start = if lp[(k + 1) % 4].forward { e1.start() } else { e1.end() };
            assert_eq!(end, start);
        }
    }
    // Vertices are the cube's corners.
    for v in shell.vertices() {
        let p = v.point();
        assert!([p.x, p.y, p.z].iter().all(|&c| c == 0.0 || c == 10.0), "{p:?}");
    }
}

#[test]
fn warped_and_cylinder_shells_have_independent_volumes() {
    let shell = sew(warped_cube(Vector3::zeros())).unwrap();
    let v = bezier_volume(&warped_nets(), 5);
    assert!((shell.volume_mm3() - v).abs() < 1e-9 * v);
    assert_eq!(shell.report().euler_characteristic, 2);
    let shell = sew(cylinder(Vector3::zeros())).unwrap();
    let r = shell.report();
    assert_eq!((r.vertices, r.edges, r.faces), (8, 12, 6));
    let exact = std::f64::consts::PI * CYL_R * CYL_R * CYL_H;
    assert!((shell.volume_mm3() - exact).abs() < 1e-6 * exact, "{} vs {exact}", shell.volume_mm3());
}

#[test]
fn open_shell_is_rejected_naming_the_patch_and_side() {
    let mut patches = cube(5, Vector3::zeros());
    patches.pop(); // the z = 10 face
    let msg = brep_message(sew(patches));
    assert!(msg.contains("open shell") && msg.contains("patch 0 side"), "{msg}");
}

#[test]
fn mismatched_edge_is_rejected_naming_both_patches() {
    // Patch 1 (x = 10) side 0 (v = v0, z = 0) is shared with patch 4 (z = 0); move its middle
    // control point 1 µm off.
    let patches = moved(warped_cube(Vector3::zeros()), 1, (2, 0), Vector3::new(0.0, 0.0, 1e-3));
    let msg = brep_message(sew(patches));
    assert!(
        msg.contains("mismatched edge") && msg.contains("patch 1 side 0") && msg.contains("patch 4"),
        "{msg}"
    );
    // Within the tolerance (0.1 of it) the edge sews and the gap is reported.
    let patches = moved(warped_cube(Vector3::zeros()), 1, (2, 0), Vector3::new(0.0, 0.0, 1e-7));
    let shell = sew(patches).unwrap();
    assert!((shell.report().max_edge_gap_mm - 1e-7).abs() < 1e-12);
    // A different knot layout on one side of a shared edge is a mismatch too.
    let mut patches = warped_bspline_cube(9, 5);
    let s = &patches[4];
    let mut ku = s.knots_u().to_vec();
    ku[7] = 0.4; // interior knot 1/2 -> 0.4 in u (sides 0 and 2 of patch 4)
    patches[4] =
        NurbsSurface::polynomial((5, 5), ku, s.knots_v().to_vec(), (9, 9), s.control_points().to_vec())
            .unwrap();
    let msg = brep_message(sew(patches));
    assert!(msg.contains("mismatched edge") && msg.contains("patch 4") && msg.contains("knot"), "{msg}");
}

#[test]
fn inconsistent_orientation_and_non_manifold_edges_are_rejected() {
    let mut patches = cube(1, Vector3::zeros());
    patches[2] = reversed_u(&patches[2..3]).remove(0);
    let msg = brep_message(sew(patches));
    assert!(msg.contains("inconsistent orientation") && msg.contains("patch 2"), "{msg}");

    let mut patches = cube(1, Vector3::zeros());
    patches.push(patches[5].clone());
    let msg = brep_message(sew(patches));
    assert!(msg.contains("non-manifold"), "{msg}");

    let mut patches = cube(1, Vector3::zeros());
    patches.extend(cube(1, Vector3::new(20.0, 0.0, 0.0)));
    let msg = brep_message(sew(patches));
    assert!(msg.contains("2 separate closed shells") && msg.contains("patch 6"), "{msg}");
}

#[test]
fn degenerate_side_and_bad_tolerance_are_rejected() {
    // A patch whose side 0 collapses to one point (a triangle-like patch).
    let net = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 1.0, 0.0),
    ];
    let s = NurbsSurface::bezier((1, 1), net).unwrap();
    let msg = brep_message(sew(vec![s]));
    assert!(msg.contains("patch 0 side 0") && msg.contains("collapses"), "{msg}");
    let r = sew_patches(cube(1, Vector3::zeros()), &SewOptions { tolerance_mm: 0.0, ..Default::default() });
    assert!(matches!(r, Err(SplineError::CadExport(_))), "{r:?}");
    assert!(matches!(sew(Vec::new()), Err(SplineError::InvalidBrep(_))));
}

#[test]
fn inward_shell_is_flipped_or_refused_by_policy() {
    let inward = reversed_u(&cube(1, Vector3::zeros()));
    let shell = sew(inward.clone()).unwrap();
    let r = shell.report();
    assert!(r.flipped && (r.signed_volume_mm3 + 1000.0).abs() < 1e-10);
    assert!((shell.volume_mm3() - 1000.0).abs() < 1e-10);
    for f in shell.faces() {
        assert!(!f.same_sense());
        let (s, l) = (f.sides(), f.outer_loop());
        assert_eq!(l[0].edge, s[3].edge);
        assert_eq!(l[0].forward, !s[3].forward);
    }
    let r = sew_patches(
        inward,
        &SewOptions { orientation: OrientationPolicy::RequireOutward, ..Default::default() },
    );
    let msg = brep_message(r);
    assert!(msg.contains("point into the solid"), "{msg}");
}

fn bodies() -> Vec<Body> {
    vec![
        Body {
            name: "cortical".into(),
            material: Some("cortical bone".into()),
            shell: sew(warped_cube(Vector3::zeros())).unwrap(),
        },
        Body {
            name: "tooth".into(),
            material: None,
            shell: sew(cylinder(Vector3::new(0.0, 20.0, 0.0))).unwrap(),
        },
    ]
}

fn provenance() -> Provenance {
    Provenance::new("nurbs fit", serde_json::json!({"spacing_mm": 7.0, "degree": 5, "note": "it's"}))
        .with_input("jaw_smooth.obj", b"mesh bytes")
}

fn count(text: &str, what: &str) -> usize {
    text.matches(what).count()
}

#[test]
fn step_text_is_deterministic_and_complete() {
    let opts = StepOptions {
        timestamp: "2026-12-14T09:30:00".into(),
        provenance: Some(provenance()),
        file_name: "jaw.step".into(),
        ..Default::default()
    };
    let a = write_step(&bodies(), &opts).unwrap();
    let b = write_step(&bodies(), &opts).unwrap();
    assert_eq!(a, b, "same input, same bytes");
    assert!(a.starts_with("ISO-10303-21;\nHEADER;\n") && a.ends_with("ENDSEC;\nEND-ISO-10303-21;\n"));
    assert!(a.contains("FILE_NAME('jaw.step','2026-12-14T09:30:00'"));
    assert!(a.contains("AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }"));
    assert!(a.contains(&format!("sha256 {}", jawcad_core::provenance::sha256_hex(b"mesh bytes"))));
    assert!(a.contains("\"note\":\"it''s\""), "provenance parameters, apostrophe doubled");
    // Topology of two 8-vertex, 12-edge, 6-face shells.
    let one = |s: &str| count(&a, &format!("={s}("));
    assert_eq!(one("VERTEX_POINT"), 16);
    assert_eq!(one("EDGE_CURVE"), 24);
    assert_eq!(one("ORIENTED_EDGE"), 48);
    assert_eq!(one("EDGE_LOOP"), 12);
    assert_eq!(one("FACE_OUTER_BOUND"), 12);
    assert_eq!(one("ADVANCED_FACE"), 12);
    assert_eq!(one("CLOSED_SHELL"), 2);
    assert_eq!(one("MANIFOLD_SOLID_BREP"), 2);
    assert_eq!(one("PRODUCT"), 2);
    // Polynomial faces as the simple entity, the cylinder's as the rational complex entity.
    assert_eq!(one("B_SPLINE_SURFACE_WITH_KNOTS"), 6);
    assert_eq!(count(&a, "RATIONAL_B_SPLINE_SURFACE("), 6);
    assert!(a.contains("MANIFOLD_SOLID_BREP('cortical',") && a.contains("MANIFOLD_SOLID_BREP('tooth',"));
    assert!(a.contains("PRODUCT('cortical','cortical','cortical bone',"));
    assert!(a.contains("DESCRIPTIVE_REPRESENTATION_ITEM('material name','cortical bone')"));
    assert!(a.contains("SI_UNIT(.MILLI.,.METRE.)") && a.contains("LENGTH_MEASURE(1.E-6)"));
    // Another time stamp changes the header only.
    let c = write_step(&bodies(), &StepOptions { timestamp: "2027-01-01T00:00:00".into(), ..opts.clone() })
        .unwrap();
    let data = |t: &str| t[t.find("DATA;").unwrap()..].to_string();
    assert_ne!(a, c);
    assert_eq!(data(&a), data(&c));
    let ap242 = write_step(&bodies(), &StepOptions { schema: StepSchema::Ap242, ..opts.clone() }).unwrap();
    assert!(ap242.contains("AP242_MANAGED_MODEL_BASED_3D_ENGINEERING_MIM_LF"));
    // Bad requests.
    let bad = write_step(&bodies(), &StepOptions { timestamp: "yesterday".into(), ..opts.clone() });
    assert!(matches!(bad, Err(SplineError::CadExport(_))));
    let mut unnamed = bodies();
    unnamed[1].name = " ".into();
    assert!(matches!(write_step(&unnamed, &opts), Err(SplineError::CadExport(_))));
    assert!(matches!(write_step(&[], &opts), Err(SplineError::CadExport(_))));
}

/// The parameter data of the entity whose directory entry is `de`, split at the delimiters.
fn iges_params(text: &str, de: usize) -> Vec<String> {
    let mut s = String::new();
    for l in text.lines().filter(|l| l.as_bytes()[72] == b'P') {
        if l[65..72].trim().parse::<usize>().unwrap() == de {
            s.push_str(&l[..64]);
        }
    }
    s.trim_end().trim_end_matches(';').split(',').map(|t| t.trim().to_string()).collect()
}

#[test]
fn iges_text_is_deterministic_fixed_column_and_complete() {
    let opts = IgesOptions {
        timestamp: "2026-12-14T09:30:00".into(),
        provenance: Some(provenance()),
        ..Default::default()
    };
    let bodies = bodies();
    let a = write_iges(&bodies, &opts).unwrap();
    assert_eq!(a, write_iges(&bodies, &opts).unwrap(), "same input, same bytes");
    // Fixed 80 columns, sections S, G, D, P, T in order with consecutive sequence numbers.
    let mut counts = std::collections::BTreeMap::new();
    let mut last = b'S';
    for l in a.lines() {
        assert_eq!(l.len(), 80, "{l}");
        let sec = l.as_bytes()[72];
        assert!("SGDPT".find(sec as char).unwrap() >= "SGDPT".find(last as char).unwrap(), "{l}");
        last = sec;
        let n = counts.entry(sec).or_insert(0usize);
        *n += 1;
        assert_eq!(l[73..].trim().parse::<usize>().unwrap(), *n, "{l}");
    }
    let t = a.lines().last().unwrap();
    let expect =
        format!("S{:>7}G{:>7}D{:>7}P{:>7}", counts[&b'S'], counts[&b'G'], counts[&b'D'], counts[&b'P']);
    assert_eq!(&t[..32], expect);
    assert!(a.contains("2HMM") && a.contains("15H20261214.093000"));
    assert!(a.contains("body 1: name 'cortical' material 'cortical bone'"));
    // Entity types from the directory: per shell 1 solid, 1 shell, 6 faces, 6 loops, 12 curves,
    // 6 surfaces, 1 vertex list, 1 edge list, 1 name.
    let mut types = std::collections::BTreeMap::new();
    let de: Vec<&str> = a.lines().filter(|l| l.as_bytes()[72] == b'D').collect();
    for pair in de.chunks(2) {
        let ty: u32 = pair[0][..8].trim().parse().unwrap();
        *types.entry(ty).or_insert(0) += 1;
    }
    let expected: std::collections::BTreeMap<u32, usize> =
        [(126, 24), (128, 12), (186, 2), (406, 2), (502, 2), (504, 2), (508, 12), (510, 12), (514, 2)].into();
    assert_eq!(types, expected);
    // The first surface (directory entry of the first 128) reads back bit for bit.
    let first128 = de.iter().position(|l| l[..8].trim() == "128").unwrap() + 1;
    let p = iges_params(&a, first128);
    let s = bodies[0].shell.faces()[0].surface();
    assert_eq!(p[0], "128");
    assert_eq!(&p[1..5], ["5", "5", "5", "5"]);
    assert_eq!(p[7], "1", "polynomial");
    let nums: Vec<f64> = p[10..].iter().map(|t| t.replace('E', "e").parse().unwrap()).collect();
    assert_eq!(&nums[..12], s.knots_u());
    assert_eq!(&nums[12..24], s.knots_v());
    let pts = &nums[24 + 36..24 + 36 + 108];
    for j in 0..6 {
        for i in 0..6 {
            let q = s.control_point(i, j);
            let k = 3 * (j * 6 + i);
            assert_eq!([pts[k], pts[k + 1], pts[k + 2]], [q.x, q.y, q.z]);
        }
    }
    assert_eq!(nums.len(), 24 + 36 + 108 + 4);
    // The cylinder's surfaces are written rational with their weights.
    let cyl128 =
        de.iter().enumerate().filter(|(k, l)| k % 2 == 0 && l[..8].trim() == "128").nth(6).unwrap().0 + 1;
    let p = iges_params(&a, cyl128);
    assert_eq!(p[7], "0", "rational");
    let bad = write_iges(&bodies, &IgesOptions { timestamp: "2026-12-14".into(), ..opts.clone() });
    assert!(matches!(bad, Err(SplineError::CadExport(_))));
}

/// The STEP DATA section as `id -> entity text` (test files hold no `;` inside strings).
fn step_entities(text: &str) -> std::collections::BTreeMap<usize, String> {
    let data = &text[text.find("DATA;").unwrap() + 5..text.rfind("ENDSEC;").unwrap()];
    let flat: String = data.chars().filter(|&c| c != '\n').collect();
    flat.split(';')
        .filter(|s| s.starts_with('#'))
        .map(|s| {
            let (id, body) = s[1..].split_once('=').unwrap();
            (id.parse().unwrap(), body.to_string())
        })
        .collect()
}

/// The `#n` references of an entity, in order.
fn step_refs(body: &str) -> Vec<usize> {
    let b = body.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'#' {
            let j = (i + 1..b.len()).find(|&j| !b[j].is_ascii_digit()).unwrap_or(b.len());
            out.push(body[i + 1..j].parse().unwrap());
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// Walks the STEP file's topology: every loop closes (each oriented edge ends where the next
/// starts), every edge curve is used by exactly two oriented edges of opposite sense, and the
/// polyhedron of the loops' corners (in loop order, around the face normal) has positive volume
/// (returned, mm³).
fn check_step_topology(text: &str) -> f64 {
    let ents = step_entities(text);
    let sense = |b: &str| b.trim_end_matches(')').ends_with(".T.");
    let point = |id: usize| -> [f64; 3] {
        let b = &ents[&step_refs(&ents[&id])[0]];
        let inner = &b[b.rfind('(').unwrap() + 1..b.find(')').unwrap()];
        let v: Vec<f64> = inner.split(',').map(|t| t.replace('E', "e").parse().unwrap()).collect();
        [v[0], v[1], v[2]]
    };
    let mut uses: std::collections::BTreeMap<usize, Vec<bool>> = Default::default();
    let mut volume = 0.0;
    for body in ents.values().filter(|b| b.starts_with("ADVANCED_FACE(")) {
        let bound = &ents[&step_refs(body)[0]];
        assert!(bound.starts_with("FACE_OUTER_BOUND(") && sense(bound));
        let lp = &ents[&step_refs(bound)[0]];
        let mut corners = Vec::new();
        let oes = step_refs(lp);
        let ends: Vec<(usize, usize)> = oes
            .iter()
            .map(|oe| {
                let o = &ents[oe];
                let e = step_refs(o)[0];
                let ec = &ents[&e];
                let r = step_refs(ec);
                uses.entry(e).or_default().push(sense(o));
                if sense(o) {
                    (r[0], r[1])
                } else {
                    (r[1], r[0])
                }
            })
            .collect();
        for k in 0..ends.len() {
            assert_eq!(ends[k].1, ends[(k + 1) % ends.len()].0, "loop {lp} does not close");
            corners.push(point(ends[k].0));
        }
        // Fan of triangles from corner 0: Σ det(a, b, c) / 6.
        for k in 1..corners.len() - 1 {
            let (a, b, c) = (corners[0], corners[k], corners[k + 1]);
            volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0;
        }
    }
    for (e, s) in &uses {
        assert!(s.len() == 2 && s[0] != s[1], "edge #{e} used {s:?}");
    }
    volume
}

#[test]
fn step_topology_closes_and_faces_point_outward() {
    let opts = StepOptions::default();
    for (what, patches) in
        [("cube", cube(1, Vector3::zeros())), ("inward cube", reversed_u(&cube(1, Vector3::zeros())))]
    {
        let b = Body { name: what.into(), material: None, shell: sew(patches).unwrap() };
        let v = check_step_topology(&write_step(&[b], &opts).unwrap());
        // The corner polyhedron of a bilinear cube is the cube.
        assert!((v - 1000.0).abs() < 1e-9, "{what}: {v}");
    }
    let b = Body { name: "cyl".into(), material: None, shell: sew(cylinder(Vector3::zeros())).unwrap() };
    let v = check_step_topology(&write_step(&[b], &opts).unwrap());
    // Corners: two squares of side 4√2 at z = 0 and 7 (each cap a fan over its 4 corners).
    assert!((v - 32.0 * CYL_H).abs() < 1e-9, "{v}");
}
