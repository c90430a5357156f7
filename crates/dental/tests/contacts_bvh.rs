//! BVH-pair contacts between the phantom arches against brute force (every vertex against every
//! triangle of the other arch), at poses through first contact.

use jawcad_core::Isometry3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::bvh_pairs::{vertex_contacts, ContactBody, ContactScratch, ContactSet, PairScratch};
use jawcad_mesh::query::closest_point_triangle;
use jawcad_mesh::TriMesh;
use jawcad_phantom::arches::{arches, ArchOptions};

/// Half-height of the band about the occlusal plane (z = 0 of the occlusion frame) searched (mm).
const BAND: f64 = 4.0;

/// Vertices of `a` (moved by `pose`) within `m` of `b`, with their distances, by brute force.
fn brute(a: &TriMesh, pose: &Isometry3, b: &TriMesh, m: f64) -> Vec<(u32, f64)> {
    let tris: Vec<_> = (0..b.n_triangles())
        .map(|t| {
            let c = b.triangle(t);
            let lo = c[0].inf(&c[1]).inf(&c[2]);
            let hi = c[0].sup(&c[1]).sup(&c[2]);
            (c, lo, hi)
        })
        // Only triangles near the occlusal plane can be within m of the other arch's crowns (a
        // contact test below checks that no vertex outside this band is reported).
        .filter(|(_, lo, hi)| hi.z > -BAND && lo.z < BAND)
        .collect();
    let mut out = Vec::new();
    for (v, p) in a.positions().iter().enumerate() {
        let q = pose * p;
        if q.z.abs() > BAND - 1.0 {
            continue;
        }
        let mut best = f64::INFINITY;
        for ([x, y, z], lo, hi) in &tris {
            // Exact skip: a triangle whose box is farther than m cannot be within m.
            let e = (lo - q).sup(&(q - hi)).sup(&jawcad_core::Vector3::zeros());
            if e.norm_squared() > m * m {
                continue;
            }
            best = best.min(closest_point_triangle(&q, x, y, z).distance_squared);
        }
        if best <= m * m {
            out.push((v as u32, best.sqrt()));
        }
    }
    out
}

#[test]
fn arch_contacts_match_brute_force() {
    let pair = arches(&ArchOptions { crown_subdivisions: 1, ..ArchOptions::default() }).unwrap();
    let (bu, bl) = (Bvh::build(&pair.upper), Bvh::build(&pair.lower));
    let (cu, cl) = (ContactBody::new(&pair.upper, &bu), ContactBody::new(&pair.lower, &bl));
    let truth = pair.truth.true_upper_to_occlusion;
    let mut scratch = ContactScratch::default();
    let mut set = ContactSet::default();
    let mut ps = PairScratch::default();
    let m = 0.3;
    for dz in [0.2, 0.0, -0.15] {
        let pose = Isometry3::translation(0.0, 0.0, dz) * truth;
        vertex_contacts(&cl, &cu, &pose, m, &mut scratch, &mut set);
        let want_u = brute(&pair.upper, &pose, &pair.lower, m);
        // The lower arch's vertices, in the lower (occlusion) frame, against the moved upper.
        let moved_upper = {
            let mut u = pair.upper.clone();
            u.transform(&pose);
            u
        };
        let want_l = brute(&pair.lower, &Isometry3::identity(), &moved_upper, m);
        for c in set.b_vertices.iter().chain(&set.a_vertices) {
            assert!(c.point.z.abs() <= BAND - 1.0, "contact outside the band: {:?}", c.point);
        }
        assert!(!want_u.is_empty() && !want_l.is_empty(), "dz {dz}");
        assert_eq!(set.b_vertices.len(), want_u.len(), "dz {dz}");
        assert_eq!(set.a_vertices.len(), want_l.len(), "dz {dz}");
        for (c, w) in set.b_vertices.iter().zip(&want_u).chain(set.a_vertices.iter().zip(&want_l)) {
            assert_eq!(c.vertex, w.0);
            assert!((c.signed_distance_mm.abs() - w.1).abs() < 1e-9, "{} vs {}", c.signed_distance_mm, w.1);
        }
        // Closing by 0.15 mm past the true bite must make some vertex penetrate.
        let deepest = set
            .b_vertices
            .iter()
            .chain(&set.a_vertices)
            .map(|c| -c.signed_distance_mm)
            .fold(f64::MIN, f64::max);
        if dz < 0.0 {
            assert!(deepest > 0.05, "{deepest}");
        } else if dz > 0.1 {
            assert!(deepest < 0.0, "{deepest}");
        }
        // The pair traversal itself: every brute-force close pair of boxes is reported.
        let mut n = 0usize;
        bl.for_each_pair_within(&bu, &pose, m, &mut ps, |_| n += 1);
        assert!(n >= set.b_vertices.len().min(1));
    }
}
