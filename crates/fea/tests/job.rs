//! Job files (`jawcad_fea::job`): keyed parse errors, a cantilever against Timoshenko beam theory,
//! and two tied boxes in uniaxial tension against the closed form δ = FL/(EA), σ = F/A.

use jawcad_core::{NoProgress, Point3};
use jawcad_fea::job::{parse_job, run_job};
use jawcad_fea::{FeaError, SolveOptions};
use std::path::Path;

fn write_box(dir: &Path, name: &str, min: [f64; 3], max: [f64; 3]) {
    let m = jawcad_mesh::primitives::cuboid(Point3::from(min), Point3::from(max));
    jawcad_meshio::write_mesh(&dir.join(name), &m, &jawcad_meshio::WriteOptions::default()).unwrap();
}

const GOOD: &str = r#"
version = 1
[[body]]
name = "beam"
mesh = "beam.stl"
size_mm = 2.0
material = "Ti-6Al-7Nb"
[[fixed]]
body = "beam"
region = { plane = { point = [0, 0, 0], normal = [1, 0, 0], tolerance_mm = 0.01 } }
"#;

fn err_of(src: &str) -> String {
    parse_job(src, Path::new("jobs/j.toml")).unwrap_err().to_string()
}

#[test]
fn parse_errors_name_the_file_and_the_dotted_key() {
    let j = parse_job(GOOD, Path::new("jobs/j.toml")).unwrap();
    assert_eq!(j.bodies[0].mesh, Path::new("jobs/beam.stl"));
    assert_eq!(j.bodies[0].material.yield_mpa, Some(800.0));
    assert_eq!(j.fixed[0].axes, [true, true, true]);
    let cases: Vec<(String, &str)> = vec![
        (
            GOOD.replace("size_mm = 2.0", "size_mm = 2.0\ncolour = 1"),
            "jobs/j.toml: key 'body[0].colour': unknown key",
        ),
        (GOOD.replace("size_mm = 2.0", "size_mm = -2.0"), "jobs/j.toml: key 'body[0].size_mm': -2 mm"),
        (
            GOOD.replace("size_mm = 2.0", "size_mm = \"big\""),
            "jobs/j.toml: key 'body[0].size_mm': invalid type",
        ),
        (GOOD.replace("version = 1", ""), "jobs/j.toml: key 'version': missing"),
        (GOOD.replace("version = 1", "version = 2"), "jobs/j.toml: key 'version': 2"),
        (
            GOOD.replace("body = \"beam\"", "body = \"bone\""),
            "jobs/j.toml: key 'fixed[0].body': no body named \"bone\"",
        ),
        (GOOD.replace("tolerance_mm = 0.01", "tolerance_mm = 0"), "key 'fixed[0].region.plane.tolerance_mm'"),
        (GOOD.replace("\"Ti-6Al-7Nb\"", "\"steel\""), "key 'body[0].material': unknown material \"steel\""),
        (
            GOOD.replace("\"Ti-6Al-7Nb\"", "{ name = \"x\", youngs_mpa = 1000, poisson = 0.6 }"),
            "key 'body[0].material': invalid model: material \"x\"",
        ),
        (GOOD.replace("plane = {", "cone = {"), "key 'fixed[0].region"),
        (GOOD.replace("region =", "axes = \"xq\"\nregion ="), "key 'fixed[0].axes'"),
        (GOOD.to_string() + "order = \"cubic\"\n", "key 'fixed[0].order'"),
        (GOOD.replace("version = 1", "version = 1\norder = \"cubic\""), "key 'order': \"cubic\""),
        (GOOD.replace("[[fixed]]", "[[fixed]\n"), "jobs/j.toml: line "),
    ];
    for (src, want) in cases {
        let e = err_of(&src);
        assert!(e.contains(want), "got {e:?}, want {want:?}");
        assert!(!e.contains('\n'), "{e:?}");
    }
    // Errors are typed.
    assert!(matches!(
        parse_job(&GOOD.replace("[[fixed]]", "[[fixed]\n"), Path::new("j.toml")),
        Err(FeaError::JobSyntax { .. })
    ));
}

/// Cantilever 40 × 5 × 5 mm (E = 200 GPa, ν = 0.3) clamped at x = 0, total end shear P = 100 N in
/// −z spread uniformly on the face x = 40. Timoshenko: δ = PL³/(3EI) + PL/(κGA) with
/// κ = 10(1+ν)/(12+11ν) (Cowper 1966, rectangle) = 0.20725 mm; the mean tip deflection of the
/// stuffed quadratic mesh (size 1.25 mm, 4 layers) must lie within 3 % (the clamped root and the
/// end traction differ from beam theory by about 1 % at L/h = 8).
#[test]
fn cantilever_job_matches_timoshenko() {
    let dir = tempfile::tempdir().unwrap();
    write_box(dir.path(), "beam.stl", [0.0; 3], [40.0, 5.0, 5.0]);
    let src = r#"
version = 1
order = "quadratic"
[[body]]
name = "beam"
mesh = "beam.stl"
size_mm = 1.25
min_layers = 4
material = { name = "steel", youngs_mpa = 200000, poisson = 0.3, yield_mpa = 250 }
[[fixed]]
body = "beam"
region = { plane = { point = [0, 0, 0], normal = [1, 0, 0], tolerance_mm = 0.001 } }
[[force]]
body = "beam"
region = { box = { min = [39.999, -1, -1], max = [41, 6, 6] } }
force_n = [0, 0, -100]
"#;
    let path = dir.path().join("job.toml");
    let job = parse_job(src, &path).unwrap();
    let out = run_job(&job, &SolveOptions::default(), &NoProgress).unwrap();
    let r = &out.report;
    let (l, h, b, p, e, nu) = (40.0f64, 5.0f64, 5.0f64, 100.0, 200_000.0f64, 0.3f64);
    let i = b * h.powi(3) / 12.0;
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let exact = p * l.powi(3) / (3.0 * e * i) + p * l / (kappa * g * b * h);
    assert!((exact - 0.20725).abs() < 1e-5, "{exact}");
    let tip: Vec<usize> =
        (0..out.model.mesh.num_nodes()).filter(|&v| (out.model.mesh.nodes()[v].x - l).abs() < 1e-3).collect();
    assert!(tip.len() > 10);
    let mean = -tip.iter().map(|&v| out.solution.displacement_mm[v].z).sum::<f64>() / tip.len() as f64;
    let rel = (mean - exact).abs() / exact;
    println!(
        "cantilever job: Timoshenko {exact:.5} mm, FE {mean:.5} mm ({:.2} %), {} elements, {} dof",
        100.0 * rel,
        r.elements,
        r.dof
    );
    assert!(rel < 0.03, "relative error {:.3} %", 100.0 * rel);
    // The load is exactly the requested resultant, the reactions balance it.
    assert!((r.applied_force_n[2] + p).abs() < 1e-9 * p, "{:?}", r.applied_force_n);
    let react = r.solve.reaction_sum_n.unwrap();
    assert!((react[2] - p).abs() < 1e-6 * p, "{react:?}");
    // Root bending stress σ = M c / I = P L (h/2) / I = 192 MPa (beam theory, away from the clamp's
    // singularity the maximum is of this order; the nodal maximum exceeds it at the clamped edge).
    let m = &r.maxima[0];
    assert!(m.max_von_mises_mpa > 0.8 * p * l * 0.5 * h / i, "{}", m.max_von_mises_mpa);
    assert_eq!(m.safety_factor, Some(250.0 / m.max_von_mises_mpa.max(m.max_element_von_mises_mpa)));
    assert_eq!(r.bodies[0].mesh.quality.inverted, 0);
    assert_eq!(r.provenance.inputs.len(), 2);
}

/// Two boxes 20 × 5 × 5 mm end to end (x = 0..20 and 20..40), meshed at different sizes and tied at
/// x = 20, in uniaxial tension: frictionless supports on the first box's faces x = 0, y = 0 and
/// z = 0 (no lateral constraint; the last two only for x ≤ 15, since the tie skips slave nodes whose
/// master face has a support; the second box is held by the tie only), 500 N along x on x = 40. Closed form: σ_xx = F/A, u_x(x) = F x/(E A), with A the meshed
/// section (the stuffed boxes' edges are slightly rounded); within 2 % (displacement) and 3 % (mean
/// von Mises away from the ends and the interface).
#[test]
fn two_tied_boxes_in_tension_match_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    write_box(dir.path(), "a.stl", [0.0; 3], [20.0, 5.0, 5.0]);
    write_box(dir.path(), "b.obj", [20.0, 0.0, 0.0], [40.0, 5.0, 5.0]);
    let src = r#"
version = 1
order = "linear"
[[body]]
name = "a"
mesh = "a.stl"
size_mm = 2.5
material = { name = "soft", youngs_mpa = 1000, poisson = 0.3, yield_mpa = 50 }
[[body]]
name = "b"
mesh = "b.obj"
size_mm = 1.7
material = { name = "soft", youngs_mpa = 1000, poisson = 0.3 }
[[slide]]
body = "a"
region = { plane = { point = [0, 0, 0], normal = [1, 0, 0], tolerance_mm = 0.001 } }
normal = [1, 0, 0]
[[slide]]
body = "a"
region = { box = { min = [-1, -0.001, -1], max = [15, 0.001, 6] } }
normal = [0, 1, 0]
[[slide]]
body = "a"
region = { box = { min = [-1, -1, -0.001], max = [15, 6, 0.001] } }
normal = [0, 0, 1]
[[force]]
body = "b"
region = { plane = { point = [40, 0, 0], normal = [1, 0, 0], tolerance_mm = 0.001 } }
force_n = [500, 0, 0]
[[tie]]
slave = "b"
master = "a"
tolerance_mm = 0.01
"#;
    let job = parse_job(src, &dir.path().join("job.toml")).unwrap();
    let out = run_job(&job, &SolveOptions::default(), &NoProgress).unwrap();
    let r = &out.report;
    assert!(r.ties[0].tied_nodes > 10, "{:?}", r.ties[0]);
    let mesh = &out.model.mesh;
    // The stuffed boxes have slightly rounded edges: the reference uses the meshed section
    // A = V/L (mesh volume over length), measured independently of the solve.
    let vol: f64 = (0..mesh.num_elements()).map(|e| mesh.corner_volume(e)).sum();
    let a_eff = vol / 40.0;
    assert!(a_eff > 0.9 * 25.0 && a_eff <= 25.0 + 1e-9, "{a_eff}");
    let (f, e) = (500.0, 1000.0);
    let mean_ux = |x0: f64| {
        let sel: Vec<usize> =
            (0..mesh.num_nodes()).filter(|&v| (mesh.nodes()[v].x - x0).abs() < 1e-3).collect();
        assert!(sel.len() > 5, "x = {x0}");
        sel.iter().map(|&v| out.solution.displacement_mm[v].x).sum::<f64>() / sel.len() as f64
    };
    for x0 in [20.0, 40.0] {
        let exact = f * x0 / (e * a_eff);
        let fe = mean_ux(x0);
        println!("tied boxes: u_x({x0}) FE {fe:.5} mm, F x/(E A) {exact:.5} mm");
        assert!((fe - exact).abs() < 0.02 * exact, "x = {x0}: {fe} vs {exact}");
    }
    // Stress in the middle of each box: σ_xx = F/A.
    let sigma = f / a_eff;
    for (lo, hi) in [(5.0, 15.0), (25.0, 35.0)] {
        let els: Vec<usize> = (0..mesh.num_elements())
            .filter(|&el| {
                let x = mesh.element(el).iter().map(|&v| mesh.nodes()[v as usize].x).sum::<f64>() / 4.0;
                x > lo && x < hi
            })
            .collect();
        let mean =
            els.iter().map(|&el| out.stresses.element_von_mises_mpa[el]).sum::<f64>() / els.len() as f64;
        println!("tied boxes: mean von Mises in x {lo}..{hi}: {mean:.3} MPa, F/A {sigma:.3} MPa");
        assert!((mean - sigma).abs() < 0.03 * sigma, "{mean} vs {sigma}");
    }
    let m0 = &r.maxima[0];
    assert_eq!(m0.safety_factor, Some(50.0 / m0.max_von_mises_mpa.max(m0.max_element_von_mises_mpa)));
    assert_eq!(r.maxima[1].safety_factor, None);
    assert!((r.applied_force_n[0] - f).abs() < 1e-9 * f);
}

/// `[[contact]]` takes `friction` (Coulomb μ, default 0); a negative one is a keyed error.
#[test]
fn contact_friction_is_parsed_and_checked() {
    let two = r#"
version = 1
[[body]]
name = "bone"
mesh = "bone.stl"
size_mm = 2.0
material = "cortical-bone"
[[body]]
name = "screw"
mesh = "screw.stl"
size_mm = 0.5
material = "Ti-6Al-7Nb"
[[fixed]]
body = "bone"
region = { plane = { point = [0, 0, 0], normal = [1, 0, 0], tolerance_mm = 0.01 } }
[[contact]]
slave = "screw"
master = "bone"
"#;
    let j = parse_job(two, Path::new("j.toml")).unwrap();
    assert_eq!(j.contacts[0].friction, 0.0);
    let j = parse_job(&format!("{two}friction = 0.3\n"), Path::new("j.toml")).unwrap();
    assert_eq!(j.contacts[0].friction, 0.3);
    let e = parse_job(&format!("{two}friction = -0.1\n"), Path::new("j.toml")).unwrap_err().to_string();
    assert!(e.contains("key 'contact[0].friction'"), "{e}");
}
