//! The built-in phantom CT (known truth: the mandible's signed-distance field) through the chain.
//!
//! Voxel size: the issue asks for 0.1 mm mean distance at 0.3 mm voxels; one test runs exactly that
//! (about 5 s in a debug build). The others run at 0.75 mm for speed and scale the tolerance with the
//! voxel (marching-cubes and partial-volume errors are proportional to it): mean |distance| ≤
//! 0.1 · 0.75 / 0.3 = 0.25 mm. `cargo run --release -p jawcad-ct --example phantom_distance -- 0.3`
//! prints the 0.3 mm figures of every variant (docs/ct.md).

use jawcad_core::NoProgress;
use jawcad_ct::clean::CleanOptions;
use jawcad_ct::segment::Selection;
use jawcad_ct::{mandible_from_scan, CtError, MandibleOptions};
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_phantom::ct::{jaw_ct, CtOptions, Teeth};
use jawcad_phantom::mandible::MandibleSdf;
use jawcad_volume::Volume;

const VOXEL_MM: f64 = 0.75;

fn phantom() -> jawcad_phantom::ct::JawCt {
    jaw_ct(&CtOptions { voxel_mm: [VOXEL_MM; 3], teeth: Teeth::None, margin_mm: 4.0, ..Default::default() })
        .unwrap()
}

#[test]
fn ct_phantom_raw_surface_is_within_a_scaled_0_1_mm_of_the_true_mandible() {
    let ct = phantom();
    let sdf = MandibleSdf::new(1.0).unwrap();
    let opts = MandibleOptions {
        clean: CleanOptions::none(),
        segment: jawcad_ct::segment::SegmentOptions { selection: Selection::Largest, ..Default::default() },
        ..Default::default()
    };
    let (res, report) = mandible_from_scan(&ct.volume, &opts, &NoProgress).unwrap();
    let m = &res.mesh;
    let unfiltered = MandibleOptions { filters: jawcad_ct::filters::FilterOptions::none(), ..opts.clone() };
    let (res_u, _) = mandible_from_scan(&ct.volume, &unfiltered, &NoProgress).unwrap();
    let du: Vec<f64> = res_u.mesh.positions().iter().map(|p| sdf.distance(p)).collect();
    let mean_u = du.iter().map(|x| x.abs()).sum::<f64>() / du.len() as f64;
    let mean_signed_u = du.iter().sum::<f64>() / du.len() as f64;
    eprintln!("unfiltered: mean |d| {mean_u:.4} mm, mean d {mean_signed_u:.4} mm");
    let d: Vec<f64> = m.positions().iter().map(|p| sdf.distance(p)).collect();
    let mean_abs = d.iter().map(|x| x.abs()).sum::<f64>() / d.len() as f64;
    // Thresholding and marching cubes alone (no filter): the bound, scaled to the voxel.
    // The phantom puts +450 HU 0.22 voxel outside the true surface (its partial-volume ramp, see
    // jawcad_phantom::ct), so the error is mostly that bias: all vertices lie outside on average.
    let tol = 0.1 * VOXEL_MM / 0.3;
    assert!(mean_u <= tol, "unfiltered mean |d| {mean_u:.4} mm > {tol} mm");
    assert!(mean_signed_u > 0.0 && mean_signed_u < 0.35 * VOXEL_MM, "bias {mean_signed_u}");
    // The default chain filters to segment but places the vertices by the unfiltered values: the
    // issue's bound holds for it too.
    assert!(mean_abs <= tol, "default (filtered mask, raw values) mean |d| {mean_abs:.4} mm > {tol} mm");
    // Vertices placed by the filtered values (the paper's chain): the paper's Gaussian (σ = 1 voxel,
    // in-plane) moves the +450 HU level further out: +450 HU is below the middle (770 HU) of the
    // soft tissue (+40) to cortex (+1500) step, and blurring a step moves every level below its
    // middle outward (0.58 σ for the 28 % level of a blurred step). Bound: half a voxel.
    let paper = MandibleOptions { surface_values: jawcad_ct::SurfaceValues::Filtered, ..opts.clone() };
    let (res_f, _) = mandible_from_scan(&ct.volume, &paper, &NoProgress).unwrap();
    let mean_f = res_f.mesh.positions().iter().map(|p| sdf.distance(p).abs()).sum::<f64>()
        / res_f.mesh.n_vertices() as f64;
    eprintln!("default: mean |d| {mean_abs:.4} mm; filtered values: {mean_f:.4} mm");
    assert!(mean_f <= 0.5 * VOXEL_MM, "filtered mean |d| {mean_f:.4} mm > half a voxel");
    assert!(mean_f > mean_abs, "the Gaussian's outward shift is measurable");
    // No vertex far off: the filled mask has only the outer surface (no inner cortical wall).
    let worst = d.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(worst < 1.5 * VOXEL_MM, "vertex {worst} mm from the true surface");
    // One closed, manifold, outward piece.
    let c = check(m, &CheckOptions { self_intersections: SelfIntersectionMode::Skip, ..Default::default() });
    assert!(c.closed && c.edge_manifold && c.components == 1, "{c:?}");
    assert!(m.signed_volume() > 0.0);
    assert_eq!(report.surface.triangles, m.n_triangles());
    eprintln!(
        "phantom {VOXEL_MM} mm: mean |d| {mean_abs:.4} mm, max {worst:.3} mm, {} facets",
        m.n_triangles()
    );
}

#[test]
fn ct_phantom_clean_chain_is_closed_and_within_its_bounds_with_layers() {
    let ct = phantom();
    let opts = MandibleOptions {
        segment: jawcad_ct::segment::SegmentOptions { selection: Selection::Largest, ..Default::default() },
        layers: Some(Default::default()),
        ..Default::default()
    };
    let (res, report) = mandible_from_scan(&ct.volume, &opts, &NoProgress).unwrap();
    let steps = &report.clean.steps;
    let names: Vec<&str> = steps.iter().map(|s| s.step.as_str()).collect();
    assert_eq!(names, ["raw", "decimate", "remesh", "holes", "pieces", "smooth"]);
    // The paper's ratio: 4.3 % of the raw facets after decimation (a closed mesh loses them in pairs).
    let ratio = steps[1].triangles as f64 / steps[0].triangles as f64;
    assert!((ratio - 0.043).abs() < 0.002, "decimation ratio {ratio}");
    // The raw surface measured against itself deviates by nothing.
    assert!(steps[0].max_deviation_mm < 1e-9);
    let c = check(&res.mesh, &CheckOptions::default());
    assert!(c.closed && c.edge_manifold && c.components == 1, "{c:?}");
    assert_eq!(c.self_intersections.map(|s| s.count), Some(0));
    // Volume kept within 2 % through the chain.
    let (v0, v1) = (steps[0].volume_mm3, res.mesh.signed_volume());
    assert!((v1 - v0).abs() / v0 < 0.02, "volume {v0} → {v1}");
    // Layers: the spongiosa core is a closed surface inside the bone surface, not touching it.
    let lr = report.layers.as_ref().unwrap();
    let core = res.layers.as_ref().unwrap().spongiosa.as_ref().unwrap();
    let cc =
        check(core, &CheckOptions { self_intersections: SelfIntersectionMode::Skip, ..Default::default() });
    assert!(cc.closed && cc.edge_manifold, "{cc:?}");
    assert_eq!((lr.intersections, lr.spongiosa_self_intersections), (0, 0), "{lr:?}");
    assert!(lr.min_gap_mm > 0.0);
    assert!(core.signed_volume() > 0.0 && core.signed_volume() < v1);
    // No teeth in this phantom: the enamel threshold finds nothing and says so.
    assert!(!lr.teeth_separable);
    assert_eq!(lr.materials[0].youngs_mpa, 14_500.0);
    assert_eq!(lr.materials[1].poisson, 0.3);
}

#[test]
fn ct_air_only_scan_is_a_typed_error() {
    let v = Volume::<i16>::filled([20, 20, 20], [1.0; 3], -1000).unwrap();
    let err = mandible_from_scan(&v, &MandibleOptions::default(), &NoProgress).unwrap_err();
    assert!(matches!(err, CtError::Empty { stage: "threshold", .. }), "{err}");
}

/// The figure itself: at the paper's 0.3 mm voxels the default chain's raw surface lies
/// within 0.1 mm (mean |distance|) of the phantom's true mandible. (Measured here 0.093 mm; the
/// phantom's own partial-volume ramp puts +450 HU 0.22 voxel = 0.066 mm outside its surface, so
/// most of that is the phantom's bias, not the chain's.)
#[test]
fn ct_phantom_at_0_3_mm_voxels_is_within_0_1_mm_of_the_true_mandible() {
    let ct =
        jaw_ct(&CtOptions { voxel_mm: [0.3; 3], teeth: Teeth::None, margin_mm: 4.0, ..Default::default() })
            .unwrap();
    let sdf = MandibleSdf::new(1.0).unwrap();
    let opts = MandibleOptions {
        clean: CleanOptions::none(),
        segment: jawcad_ct::segment::SegmentOptions { selection: Selection::Largest, ..Default::default() },
        ..Default::default()
    };
    let (res, _) = mandible_from_scan(&ct.volume, &opts, &NoProgress).unwrap();
    let n = res.mesh.n_vertices() as f64;
    let mean = res.mesh.positions().iter().map(|p| sdf.distance(p).abs()).sum::<f64>() / n;
    eprintln!("0.3 mm phantom: {} facets, mean |d| {mean:.4} mm", res.mesh.n_triangles());
    assert!(mean <= 0.1, "mean |d| {mean:.4} mm > 0.1 mm");
}
