//! Regression tests of the fast self-intersection search (prepared triangles, float-filtered plane
//! sides, shared corners by canonical id, its own Morton tree): hand-made closed-form cases for the
//! neighbour special cases, and randomized comparisons against the plain exact quadratic search
//! (`self_intersections_brute_force`) and against the search over the caller's BVH.

use jawcad_core::Point3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::primitives::icosphere;
use jawcad_mesh::selfintersect::{
    self_intersections, self_intersections_brute_force, self_intersections_with_bvh, SelfIntersectOptions,
};
use jawcad_mesh::TriMesh;

fn pt(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

fn all() -> SelfIntersectOptions {
    SelfIntersectOptions { max_pairs: usize::MAX }
}

/// Pairs found by the fast search, checked against the plain search and the BVH variant.
fn pairs(m: &TriMesh) -> Vec<(u32, u32)> {
    let fast = self_intersections(m, &all());
    assert_eq!(fast, self_intersections_brute_force(m, &all()));
    assert_eq!(fast, self_intersections_with_bvh(m, &Bvh::build(m), &all()));
    assert_eq!(fast.count, fast.first_pairs.len());
    fast.first_pairs
}

/// The same triangles unwelded: every triangle gets its own three vertices.
fn soup(m: &TriMesh) -> TriMesh {
    let mut p = Vec::new();
    let mut f = Vec::new();
    for t in 0..m.n_triangles() {
        let k = p.len() as u32;
        p.extend(m.triangle(t));
        f.push([k, k + 1, k + 2]);
    }
    TriMesh::new(p, f).unwrap()
}

#[test]
fn shared_edge_fold_hinge_and_near_fold() {
    // Triangle 0 = (0,0,0) (2,0,0) (0,2,0) in z = 0; triangle 1 shares edge 0-1.
    let base = vec![pt(0.0, 0.0, 0.0), pt(2.0, 0.0, 0.0), pt(0.0, 2.0, 0.0)];
    let with = |d: Point3| {
        let mut p = base.clone();
        p.push(d);
        TriMesh::new(p, vec![[0, 1, 2], [1, 0, 3]]).unwrap()
    };
    // Folded flat onto triangle 0 (opposite corner on the same side of the edge, in the plane).
    let fold = with(pt(1.5, 1.0, 0.0));
    assert_eq!(pairs(&fold), vec![(0, 1)]);
    assert_eq!(pairs(&soup(&fold)), vec![(0, 1)]);
    // Folded to within 1e-13 mm of the plane: not coplanar, so they touch only on the edge. The
    // float filter cannot decide this sign; the exact predicate must.
    for z in [1e-13, -1e-13, 1e-300] {
        assert_eq!(pairs(&with(pt(1.5, 1.0, z))), vec![], "z = {z}");
    }
    // Hinge (a real dihedral angle) and flat continuation: the shared edge only.
    assert_eq!(pairs(&with(pt(0.7, -1.0, 0.8))), vec![]);
    assert_eq!(pairs(&with(pt(1.0, -1.0, 0.0))), vec![]);
    // Opposite corner on the shared edge's line: triangle 1 is degenerate and skipped.
    let line = with(pt(3.0, 0.0, 0.0));
    assert_eq!(pairs(&line), vec![]);
    assert_eq!(self_intersections(&line, &all()).degenerate_skipped, 1);
}

#[test]
fn shared_vertex_piercing_and_coplanar_wedges() {
    // p = (0,0,0) (1,0,0) (0,1,0); q shares corner 0.
    let mk = |c: Point3, d: Point3| {
        TriMesh::new(
            vec![pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.0, 1.0, 0.0), c, d],
            vec![[0, 1, 2], [0, 3, 4]],
        )
        .unwrap()
    };
    // q spans the segment from the origin to (0.2, 0.2, 0) inside p (the z = 0 section of q is
    // {(0.4 s, 0.4 s, 0): s in [0, 1/2]}): they meet beyond the shared corner.
    let pierce = mk(pt(0.2, 0.2, -1.0), pt(0.2, 0.2, 1.0));
    assert_eq!(pairs(&pierce), vec![(0, 1)]);
    assert_eq!(pairs(&soup(&pierce)), vec![(0, 1)]);
    // Mirrored to x, y < 0: the section leaves p at once; only the corner is shared.
    assert_eq!(pairs(&mk(pt(-0.2, -0.2, -1.0), pt(-0.2, -0.2, 1.0))), vec![]);
    // q's far edge crosses p's plane exactly on p's edge x = 0 (at (0, 0.5, 0)): touching counts.
    assert_eq!(pairs(&mk(pt(0.0, 0.5, -1.0), pt(0.0, 0.5, 1.0))), vec![(0, 1)]);
    // ... and just outside it (x = -1e-12): only the corner.
    assert_eq!(pairs(&mk(pt(-1e-12, 0.5, -1.0), pt(-1e-12, 0.5, 1.0))), vec![]);
    // Coplanar wedges from the shared corner: overlapping, touching along a ray, disjoint.
    assert_eq!(pairs(&mk(pt(1.0, 0.5, 0.0), pt(2.0, 3.0, 0.0))), vec![(0, 1)]);
    assert_eq!(pairs(&mk(pt(0.0, 1.0, 0.0) * 2.0, pt(-1.0, 1.0, 0.0))), vec![(0, 1)]);
    assert_eq!(pairs(&mk(pt(-1.0, 0.5, 0.0), pt(-2.0, -3.0, 0.0))), vec![]);
    // Tilted fan neighbour (a clean vertex of a surface).
    assert_eq!(pairs(&mk(pt(-1.0, 0.0, 0.3), pt(0.0, -1.0, 0.2))), vec![]);
}

#[test]
fn coplanar_overlapping_neighbours_and_duplicates() {
    // A flat square (0,0)-(2,2) split along its diagonal plus a third triangle sharing edge 1-2
    // and lying back over the square (coplanar, same side as triangle 0): it overlaps 0 and 1.
    let p =
        vec![pt(0.0, 0.0, 5.0), pt(2.0, 0.0, 5.0), pt(2.0, 2.0, 5.0), pt(0.0, 2.0, 5.0), pt(1.0, 0.5, 5.0)];
    let m = TriMesh::new(p.clone(), vec![[0, 1, 2], [0, 2, 3], [1, 2, 4]]).unwrap();
    // Triangle 2 = (2,0) (2,2) (1,0.5): inside triangle 0 (below the diagonal y = x), it shares
    // edge 1-2 with 0 (fold: corner 4 and corner 0 on the same side of x = 2) and corner 2 with
    // triangle 1, which it touches only there (the diagonal stays above it).
    assert_eq!(pairs(&m), vec![(0, 2)]);
    // Moved across the diagonal to (1, 1.5): it now covers part of triangle 1 as well.
    let mut p2 = p.clone();
    p2[4] = pt(1.0, 1.5, 5.0);
    assert_eq!(
        pairs(&TriMesh::new(p2, vec![[0, 1, 2], [0, 2, 3], [1, 2, 4]]).unwrap()),
        vec![(0, 2), (1, 2)]
    );
    // A duplicated face, once by index and once by position only.
    let dup = TriMesh::new(p.clone(), vec![[0, 1, 2], [2, 1, 0]]).unwrap();
    assert_eq!(pairs(&dup), vec![(0, 1)]);
    let mut p3 = p;
    p3.extend([pt(0.0, 0.0, 5.0), pt(2.0, 0.0, 5.0), pt(2.0, 2.0, 5.0)]);
    assert_eq!(pairs(&TriMesh::new(p3, vec![[0, 1, 2], [5, 6, 7]]).unwrap()), vec![(0, 1)]);
}

#[test]
fn signed_zero_positions_are_the_same_corner() {
    // Corner (0,0,0) written as (-0,0,0) in the second triangle: still a shared corner, so the
    // hinge does not intersect (it would if the corners were distinct points: they touch there).
    let p = vec![
        pt(0.0, 0.0, 0.0),
        pt(1.0, 0.0, 0.0),
        pt(0.0, 1.0, 0.0),
        pt(-0.0, 0.0, 0.0),
        pt(-1.0, 0.0, 0.5),
        pt(0.0, -1.0, 0.5),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [3, 4, 5]]).unwrap();
    assert_eq!(pairs(&m), vec![]);
}

/// A small deterministic generator (64-bit LCG).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn randomized_perturbed_spheres_match_the_plain_exact_search() {
    let mut rng = Rng(0x5e1f_1e55);
    let mut total = 0;
    for round in 0..12u32 {
        let mut m = icosphere(Point3::new(0.5, -0.25, 1.0), 5.0, 2 + round % 2);
        let n = m.n_vertices();
        let pos = m.positions_mut();
        // Push a few vertices through the sphere (to the far side, or a random way).
        for _ in 0..3 + round as usize {
            let v = ((rng.next() * n as f64) as usize).min(n - 1);
            let c = Point3::new(0.5, -0.25, 1.0);
            let s = -0.3 - 1.2 * rng.next();
            pos[v] = c + (pos[v] - c) * s;
        }
        // Half the rounds: snap every coordinate to a 1/8 mm grid, so that many corners become
        // exactly coplanar or collinear (exercises the filter's fall-back and the 2-D paths).
        if round % 2 == 1 {
            for p in pos.iter_mut() {
                *p = p.map(|x| (x * 8.0).round() / 8.0);
            }
        }
        let fast = self_intersections(&m, &all());
        let plain = self_intersections_brute_force(&m, &all());
        assert_eq!(fast, plain, "round {round}");
        assert_eq!(fast, self_intersections_with_bvh(&m, &Bvh::build(&m), &all()), "round {round}");
        let su = soup(&m);
        let fs = self_intersections(&su, &all());
        assert_eq!(fs, self_intersections_brute_force(&su, &all()), "soup, round {round}");
        // Same answer with one thread and with two, and the same first pairs when truncated.
        let opts = SelfIntersectOptions { max_pairs: 7 };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| self_intersections(&m, &opts));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| self_intersections(&m, &opts));
        assert_eq!(one, two);
        assert_eq!(one.count, plain.count);
        assert_eq!(one.first_pairs, plain.first_pairs[..plain.count.min(7)]);
        total += plain.count;
    }
    // The perturbations do produce intersections (the comparison is not of empty sets).
    assert!(total > 100, "total {total}");
}

#[test]
fn two_interpenetrating_spheres_match_the_plain_search() {
    let mut m = icosphere(Point3::origin(), 5.0, 3);
    m.append(&icosphere(Point3::new(3.0, 1.0, 0.5), 4.0, 2));
    let fast = self_intersections(&m, &all());
    assert!(fast.count > 0);
    assert_eq!(fast, self_intersections_brute_force(&m, &all()));
    // Every intersecting pair has one triangle of each sphere (each sphere alone is clean).
    let n0 = 20 * 4u32.pow(3);
    assert!(fast.first_pairs.iter().all(|&(i, j)| i < n0 && j >= n0));
}
