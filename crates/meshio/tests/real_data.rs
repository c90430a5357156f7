//! Real meshes from `../shared/data` (skipped with a printed reason when absent), checked against the
//! counts in its SOURCES.md and trimesh 5.2.4's area and volume, recorded by
//! `.venv/bin/python tools/reference/meshio_real_data.py`.

use jawcad_meshio::read_mesh;
use std::path::PathBuf;

fn data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")).join(rel);
    if p.exists() {
        Some(p)
    } else {
        println!("skipped: {} is absent", p.display());
        None
    }
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs()
}

#[test]
fn artisynth_mandible_obj_matches_sources_and_trimesh() {
    let Some(p) = data("mandible/artisynth_dynjaw/jaw_smooth.obj") else { return };
    let m = read_mesh(&p).unwrap();
    assert_eq!((m.n_vertices(), m.n_triangles()), (20_882, 41_760));
    // trimesh: area 18577.786577276165, volume 57635.0741934129 (watertight, so the volume does not
    // depend on the origin trimesh and jawcad sum about).
    assert!(rel_close(m.area(), 18577.786577276165, 1e-12), "{}", m.area());
    assert!(rel_close(m.signed_volume(), 57635.0741934129, 1e-9), "{}", m.signed_volume());
}

#[test]
fn dental_cast_stls_weld_to_the_published_vertex_counts() {
    // trimesh (process=True merge): lower 13288 vertices, area 12921.511468305438;
    // upper 14148 vertices, area 13614.407647009866.
    for (rel, nv, nt, area) in [
        ("dental/artisynth_badin_casts/lowerteeth_mm_derived.stl", 13_288, 26_482, 12921.511468305438),
        ("dental/artisynth_badin_casts/upperteeth_mm_derived.stl", 14_148, 28_156, 13614.407647009866),
    ] {
        let Some(p) = data(rel) else { return };
        let m = read_mesh(&p).unwrap();
        assert_eq!((m.n_vertices(), m.n_triangles()), (nv, nt), "{rel}");
        assert!(rel_close(m.area(), area, 1e-9), "{rel}: {}", m.area());
    }
}
