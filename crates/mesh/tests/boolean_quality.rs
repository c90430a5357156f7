//! The seam clean-up's quality rule (issue 3: no triangle of the plate under 1°, no edge under
//! 1 µm) on placements of a countersunk cutter where the seam passes a few micrometres from a plate
//! vertex, nearly along a plate edge: the intersection pieces there are needles whose short edge
//! ends at an input vertex. The placements come from a search over random positions and spins
//! (before the clean-up also slid seam vertices along the seam, these gave 0.763° and 0.999°).

#[path = "boolean_util/mod.rs"]
mod boolean_util;

use jawcad_mesh::boolean::{difference_all, BooleanOptions};
use jawcad_mesh::topology::EdgeTopology;

/// Smallest angle (degrees) and shortest edge (mm), from the triangles' side lengths (law of
/// cosines), independent of the boolean's own report.
fn min_angle_edge(m: &jawcad_mesh::TriMesh) -> (f64, f64) {
    let (mut amin, mut emin) = (f64::INFINITY, f64::INFINITY);
    for t in 0..m.n_triangles() {
        let p = m.triangle(t);
        let l = [(p[1] - p[0]).norm(), (p[2] - p[1]).norm(), (p[0] - p[2]).norm()];
        for k in 0..3 {
            // Angle opposite side k.
            let (a, b, c) = (l[k], l[(k + 1) % 3], l[(k + 2) % 3]);
            let cos = ((b * b + c * c - a * a) / (2.0 * b * c)).clamp(-1.0, 1.0);
            amin = amin.min(cos.acos().to_degrees());
        }
        emin = emin.min(l[0].min(l[1]).min(l[2]));
    }
    (amin, emin)
}

#[test]
fn seam_needles_next_to_plate_vertices_are_cleaned_to_one_degree() {
    let plate = boolean_util::plate();
    let opts = BooleanOptions::default();
    for (x, spin) in [(39.440863024786225, 0.23049386772132274), (-45.80637119190912, 0.3785576821727933)] {
        let cutter = boolean_util::cutter(x, spin);
        let r = difference_all(&plate, &[cutter], &opts).expect("boolean");
        let topo = EdgeTopology::new(&r.mesh);
        let bad = (0..topo.n_edges()).filter(|&e| topo.face_count(e) != 2 || topo.is_inconsistent(e)).count();
        assert_eq!(bad, 0, "x {x}: not closed");
        let (a, e) = min_angle_edge(&r.mesh);
        assert!(a >= 1.0, "x {x}: smallest angle {a}°");
        assert!(e >= 1e-3, "x {x}: shortest edge {e} mm");
    }
}
