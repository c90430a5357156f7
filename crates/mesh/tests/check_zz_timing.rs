//! Temporary timing run (not a test to keep).
mod check_util;
use check_util::*;
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::repair::{repair, RepairOptions};
use jawcad_mesh::topology::EdgeTopology;
use std::time::Instant;

#[test]
fn timing() {
    let m = uv_sphere(50.0, 1000, 2000);
    println!("sphere: {} vertices, {} triangles", m.n_vertices(), m.n_triangles());
    let t = Instant::now();
    let topo = EdgeTopology::new(&m);
    println!("topology: {:.3} s ({} edges)", t.elapsed().as_secs_f64(), topo.n_edges());
    let t = Instant::now();
    let r = check(&m, &CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Skip });
    println!("check (no self-intersections): {:.3} s valid {}", t.elapsed().as_secs_f64(), r.is_valid_solid());
    let t = Instant::now();
    let r = check(&m, &CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Check });
    println!("check (with self-intersections): {:.3} s valid {}", t.elapsed().as_secs_f64(), r.is_valid_solid());
    let s = soup(&m);
    let t = Instant::now();
    let (o, _) = repair(&s, &RepairOptions::default()).unwrap();
    println!("repair of the STL-style soup ({} vertices): {:.3} s -> {} vertices", s.n_vertices(), t.elapsed().as_secs_f64(), o.n_vertices());
    let mut h = uv_sphere(10.0, 400, 800);
    remove_north_cap(&mut h, 10.0, 400, 60);
    let t = Instant::now();
    let (_, rep) = repair(&h, &RepairOptions { max_hole_diameter_mm: 20.0, ..Default::default() }).unwrap();
    let f = &rep.holes_filled[0];
    println!("repair + fill hole with {} boundary vertices: {:.3} s ({} patch triangles)", f.boundary_vertices, t.elapsed().as_secs_f64(), f.patch_triangles);
}
