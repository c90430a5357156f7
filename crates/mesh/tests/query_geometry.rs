//! Integration tests of the BVH queries, winding numbers, signed distance, mesh distance and the
//! self-intersection check against closed forms and brute force.

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::distance::{mesh_distance, Directions, DistanceOptions, Sampling, SignMode};
use jawcad_mesh::query::closest_point_triangle;
use jawcad_mesh::selfintersect::{self_intersections, SelfIntersectOptions};
use jawcad_mesh::winding::{signed_distance, WindingNumber, WindingOptions};
use jawcad_mesh::TriMesh;

// ---------------------------------------------------------------- generators

/// Icosphere of radius `r` about `c` with `level` subdivisions.
fn icosphere(r: f64, c: Point3, level: u32) -> TriMesh {
    jawcad_mesh::primitives::icosphere(c, r, level)
}

/// Axis-aligned box, 12 triangles, outward. Face x = max is split along the diagonal from
/// (max.x, min.y, min.z) to (max.x, max.y, max.z).
fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
    let mut p = Vec::new();
    for i in 0..8 {
        p.push(Point3::new(
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ));
    }
    // Corner index bits: 1 = x, 2 = y, 4 = z.
    let f = vec![
        [0, 2, 3],
        [0, 3, 1], // z = lo
        [4, 5, 7],
        [4, 7, 6], // z = hi
        [0, 1, 5],
        [0, 5, 4], // y = lo
        [2, 6, 7],
        [2, 7, 3], // y = hi
        [0, 4, 6],
        [0, 6, 2], // x = lo
        [1, 3, 7],
        [1, 7, 5], // x = hi (diagonal 1-7)
    ];
    TriMesh::new(p, f).unwrap()
}

/// Open hemisphere cap (z ≥ 0) of radius `r` on a latitude–longitude grid with `n_lon` segments and
/// `n_lat` rings; the rim is a regular `n_lon`-gon in the plane z = 0. Outward.
fn hemisphere(r: f64, n_lon: u32, n_lat: u32) -> TriMesh {
    let mut p = vec![Point3::new(0.0, 0.0, r)];
    for i in 1..=n_lat {
        let th = i as f64 / n_lat as f64 * std::f64::consts::FRAC_PI_2;
        for j in 0..n_lon {
            let ph = j as f64 / n_lon as f64 * std::f64::consts::TAU;
            let z = if i == n_lat { 0.0 } else { r * th.cos() };
            p.push(Point3::new(r * th.sin() * ph.cos(), r * th.sin() * ph.sin(), z));
        }
    }
    let ring = |i: u32, j: u32| 1 + (i - 1) * n_lon + j % n_lon;
    let mut f = Vec::new();
    for j in 0..n_lon {
        f.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..n_lat {
        for j in 0..n_lon {
            let (a, b, c, d) = (ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1));
            f.push([a, b, c]);
            f.push([a, c, d]);
        }
    }
    TriMesh::new(p, f).unwrap()
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn unit(&mut self) -> Vector3 {
        loop {
            let v = Vector3::new(self.next() * 2.0 - 1.0, self.next() * 2.0 - 1.0, self.next() * 2.0 - 1.0);
            let l = v.norm();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

fn max_edge(m: &TriMesh) -> f64 {
    (0..m.n_triangles())
        .map(|t| {
            let [a, b, c] = m.triangle(t);
            (b - a).norm().max((c - b).norm()).max((a - c).norm())
        })
        .fold(0.0, f64::max)
}

/// Largest gap between a sphere of radius `r` and an inscribed mesh with edges at most `l`: a face's
/// circumradius is at most l/√3, so its plane is at least √(r² − l²/3) from the centre.
fn sagitta(r: f64, l: f64) -> f64 {
    r - (r * r - l * l / 3.0).sqrt()
}

// ---------------------------------------------------------------- closest point

#[test]
fn closest_point_on_icosphere_matches_sphere_within_chord_error() {
    let (r, c) = (10.0, Point3::new(3.0, -2.0, 1.0));
    let m = icosphere(r, c, 4);
    let s = sagitta(r, max_edge(&m));
    assert!(s < 0.06, "sagitta {s}");
    let bvh = Bvh::build(&m);
    let mut rng = Rng(1);
    for _ in 0..2000 {
        let rho = 0.5 + rng.next() * 25.0;
        let p = c + rng.unit() * rho;
        let h = bvh.closest_point(&p).unwrap();
        let analytic = (rho - r).abs();
        // The mesh lies between the spheres of radius r − s and r.
        assert!((h.distance() - analytic).abs() <= s + 1e-9, "rho {rho}: {} vs {analytic}", h.distance());
        // The reported point lies on the reported triangle, at the reported barycentric coordinates.
        let [a, b, cc] = m.triangle(h.triangle as usize);
        let q = Point3::from(
            a.coords * h.barycentric[0] + b.coords * h.barycentric[1] + cc.coords * h.barycentric[2],
        );
        assert!((q - h.point).norm() < 1e-12);
        assert!(((h.point - p).norm_squared() - h.distance_squared).abs() < 1e-9);
    }
}

#[test]
fn bvh_equals_brute_force_exactly_including_ties_at_vertices() {
    let m = icosphere(5.0, Point3::origin(), 3);
    let bvh = Bvh::build(&m);
    let mut rng = Rng(2);
    let mut ps: Vec<Point3> = (0..400).map(|_| Point3::from(rng.unit() * (rng.next() * 12.0))).collect();
    // Points exactly on vertices and on the centre: many triangles tie.
    ps.extend(m.positions().iter().take(50).copied());
    ps.push(Point3::origin());
    let batch = bvh.closest_points(&ps);
    for (p, hb) in ps.iter().zip(&batch) {
        let (mut bd, mut bt) = (f64::INFINITY, u32::MAX);
        for t in 0..m.n_triangles() {
            let [a, b, c] = m.triangle(t);
            let d = closest_point_triangle(p, &a, &b, &c).distance_squared;
            if d < bd {
                bd = d;
                bt = t as u32;
            }
        }
        let h = bvh.closest_point(p).unwrap();
        assert_eq!(h.distance_squared, bd);
        assert_eq!(h.triangle, bt, "lowest id wins ties");
        assert_eq!(*hb, Some(h), "batch equals single");
    }
    assert!(Bvh::build(&TriMesh::default()).closest_point(&Point3::origin()).is_none());
}

#[test]
fn closest_points_is_identical_across_thread_counts() {
    let m = icosphere(5.0, Point3::origin(), 3);
    let bvh = Bvh::build(&m);
    let mut rng = Rng(9);
    let ps: Vec<Point3> = (0..5000).map(|_| Point3::from(rng.unit() * (4.0 + rng.next() * 2.0))).collect();
    let one =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| bvh.closest_points(&ps));
    let three =
        rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| bvh.closest_points(&ps));
    assert_eq!(one, three);
}

// ---------------------------------------------------------------- rays

#[test]
fn ray_hits_tilted_plane_at_analytic_parameter() {
    // A 20×20 grid on the plane z = 0.3 x + 0.2 y + 1 over [0, 20]².
    let n = 20u32;
    let h = |x: f64, y: f64| 0.3 * x + 0.2 * y + 1.0;
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(Point3::new(i as f64, j as f64, h(i as f64, j as f64)));
        }
    }
    let w = n + 1;
    let mut f = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * w + i;
            f.push([a, a + 1, a + w + 1]);
            f.push([a, a + w + 1, a + w]);
        }
    }
    let m = TriMesh::new(p, f).unwrap();
    let bvh = Bvh::build(&m);
    let normal = Vector3::new(-0.3, -0.2, 1.0);
    let mut rng = Rng(3);
    for _ in 0..500 {
        let target = Point3::new(1.0 + rng.next() * 18.0, 1.0 + rng.next() * 18.0, 0.0);
        let target = Point3::new(target.x, target.y, h(target.x, target.y));
        let dir = Vector3::new(rng.next() - 0.5, rng.next() - 0.5, -1.0 - rng.next());
        let o = target - dir * 7.0;
        // Plane: normal·(x − (0, 0, 1)) = 0  ⇒  t = normal·((0,0,1) − o) / normal·dir.
        let t = normal.dot(&(Point3::new(0.0, 0.0, 1.0) - o)) / normal.dot(&dir);
        let hit = bvh.ray_cast(&o, &dir, f64::INFINITY).expect("hits the plane");
        assert!((hit.t - t).abs() < 1e-9 && (hit.t - 7.0).abs() < 1e-9, "{} vs {t}", hit.t);
        assert!((hit.point - target).norm() < 1e-9);
        assert!(bvh.ray_cast(&o, &dir, 6.9).is_none(), "max_t bounds the search");
        assert!(bvh.ray_cast(&o, &-dir, f64::INFINITY).is_none(), "pointing away");
    }
}

#[test]
fn ray_from_sphere_centre_exits_at_radius() {
    let m = icosphere(8.0, Point3::new(1.0, 2.0, 3.0), 4);
    let s = sagitta(8.0, max_edge(&m));
    let bvh = Bvh::build(&m);
    let mut rng = Rng(4);
    for _ in 0..500 {
        let d = rng.unit();
        let hit = bvh.ray_cast(&Point3::new(1.0, 2.0, 3.0), &d, f64::INFINITY).unwrap();
        assert!(hit.t <= 8.0 + 1e-12 && hit.t >= 8.0 - s - 1e-12, "t = {}", hit.t);
        // From outside along a line through the centre: nearest hit is the near side, t = 20 − r.
        let o = Point3::new(1.0, 2.0, 3.0) - d * 20.0;
        let hit = bvh.ray_cast(&o, &d, f64::INFINITY).unwrap();
        assert!(hit.t >= 12.0 - 1e-12 && hit.t <= 12.0 + s + 1e-12, "t = {}", hit.t);
    }
}

#[test]
fn ray_cast_equals_brute_force_nearest_hit() {
    let m = icosphere(6.0, Point3::new(0.5, 0.0, -1.0), 3);
    let bvh = Bvh::build(&m);
    let mut rng = Rng(8);
    for _ in 0..300 {
        let o = Point3::from(rng.unit() * (rng.next() * 15.0));
        let d = rng.unit() * (0.5 + rng.next());
        let mut best: Option<(f64, u32)> = None;
        for t in 0..m.n_triangles() {
            let [a, b, c] = m.triangle(t);
            if let Some(h) = jawcad_mesh::query::ray_triangle(&o, &d, &a, &b, &c, 0.0, f64::INFINITY) {
                if best.is_none_or(|(bt, _)| h.t < bt) {
                    best = Some((h.t, t as u32));
                }
            }
        }
        let got = bvh.ray_cast(&o, &d, f64::INFINITY).map(|h| (h.t, h.triangle));
        assert_eq!(got, best);
    }
}

#[test]
fn self_intersections_are_identical_across_thread_counts() {
    let mut m = icosphere(5.0, Point3::origin(), 3);
    m.append(&icosphere(4.0, Point3::new(3.0, 0.0, 0.0), 3));
    let opts = SelfIntersectOptions { max_pairs: 50 };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| self_intersections(&m, &opts));
    let four = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| self_intersections(&m, &opts));
    assert!(one.count > 0);
    assert_eq!(one, four);
    assert!(one.first_pairs.windows(2).all(|w| w[0] < w[1]) && one.first_pairs.iter().all(|(i, j)| i < j));
}

#[test]
fn overlapping_box_query_matches_brute_force() {
    let m = icosphere(5.0, Point3::origin(), 3);
    let bvh = Bvh::build(&m);
    let q = jawcad_core::Aabb { min: Point3::new(-1.0, 0.5, -5.0), max: Point3::new(2.0, 6.0, 0.0) };
    let mut got = Vec::new();
    bvh.for_each_overlapping(&q, |t| got.push(t));
    got.sort_unstable();
    let want: Vec<u32> = (0..m.n_triangles() as u32)
        .filter(|&t| {
            let [a, b, c] = m.triangle(t as usize);
            let tb = jawcad_core::Aabb { min: a.inf(&b).inf(&c), max: a.sup(&b).sup(&c) };
            tb.intersects(&q)
        })
        .collect();
    assert!(!want.is_empty());
    assert_eq!(got, want);
}

// ---------------------------------------------------------------- winding numbers, signed distance

#[test]
fn winding_number_of_closed_sphere_is_one_inside_zero_outside() {
    let m = icosphere(10.0, Point3::new(-4.0, 0.0, 2.0), 4);
    let wn = WindingNumber::new(&m);
    let mut rng = Rng(5);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let rho = rng.next() * 30.0;
        if (rho - 10.0).abs() < 0.2 {
            continue;
        }
        let p = Point3::new(-4.0, 0.0, 2.0) + rng.unit() * rho;
        let w = wn.winding_number(&p);
        let expected = if rho < 10.0 { 1.0 } else { 0.0 };
        worst = worst.max((w - expected).abs());
        assert_eq!(wn.is_inside(&p), rho < 10.0);
        let we = wn.winding_number_exact(&p);
        assert!((we - expected).abs() < 1e-9, "exact sum {we}");
    }
    // Larger β converges on the exact sum (the expansion's error falls like β⁻⁴ here).
    let wb = WindingNumber::with_options(&m, &WindingOptions { beta: 4.0 });
    let mut rng = Rng(5);
    for _ in 0..300 {
        let rho = rng.next() * 30.0;
        let p = Point3::new(-4.0, 0.0, 2.0) + rng.unit() * rho;
        if (rho - 10.0).abs() > 0.2 {
            let expected = if rho < 10.0 { 1.0 } else { 0.0 };
            assert!((wb.winding_number(&p) - expected).abs() < 5e-4);
        }
    }
    // Hierarchical (three-term expansion, β = 2) error bound.
    assert!(worst < 5e-3, "worst winding-number error {worst}");
}

#[test]
fn winding_number_of_open_hemisphere_is_half_at_its_centre() {
    let r = 10.0;
    let m = hemisphere(r, 128, 32);
    let wn = WindingNumber::new(&m);
    // A point in the rim's plane inside the rim: the missing flat disk would contribute exactly ½.
    assert!((wn.winding_number_exact(&Point3::origin()) - 0.5).abs() < 1e-12);
    assert!((wn.winding_number(&Point3::origin()) - 0.5).abs() < 5e-3);
    // On the axis at height h: ½ + ½ h / √(h² + R²) for a circular rim (the 128-gon differs by ~1e-4),
    // minus the gap between the faceted cap and the sphere.
    for h in [-6.0, -2.0, 1.0, 3.0, 7.0f64] {
        let expected = 0.5 + 0.5 * h / (h * h + r * r).sqrt();
        let w = wn.winding_number(&Point3::new(0.0, 0.0, h));
        assert!((w - expected).abs() < 3e-3, "h {h}: {w} vs {expected}");
    }
}

#[test]
fn signed_distance_of_icosphere_is_radius_difference() {
    let (r, c) = (10.0, Point3::new(1.0, 1.0, 1.0));
    let m = icosphere(r, c, 4);
    let s = sagitta(r, max_edge(&m));
    let bvh = Bvh::build(&m);
    let wn = WindingNumber::new(&m);
    let mut rng = Rng(6);
    for _ in 0..1000 {
        let rho = rng.next() * 20.0;
        let p = c + rng.unit() * rho;
        let sd = signed_distance(&bvh, &wn, &p);
        // Inside the inscribed region the mesh is nearer than the sphere by at most the sagitta.
        if (rho - r).abs() > 2.0 * s {
            assert!((sd - (rho - r)).abs() <= s + 1e-9, "rho {rho}: {sd}");
        }
    }
}

// ---------------------------------------------------------------- mesh distance

#[test]
fn concentric_spheres_are_r2_minus_r1_apart() {
    let (r1, r2) = (10.0, 12.0);
    let a = icosphere(r1, Point3::origin(), 4);
    let b = icosphere(r2, Point3::origin(), 4);
    let (s1, s2) = (sagitta(r1, max_edge(&a)), sagitta(r2, max_edge(&b)));
    let res = mesh_distance(&a, &b, &DistanceOptions::default()).unwrap();
    let ab = res.report.a_to_b;
    let ba = res.report.b_to_a.unwrap();
    // A's vertices are on the sphere r1; B's surface lies between r2 − s2 and r2.
    for v in [ab.max, ab.mean, ab.rmse, ab.p50, ab.p90, ab.p95, ab.p99] {
        assert!(v >= r2 - r1 - s2 - 1e-9 && v <= r2 - r1 + 1e-9, "{v}");
    }
    for v in [ba.max, ba.mean, ba.p50] {
        assert!(v >= r2 - r1 - 1e-9 && v <= r2 - r1 + s1 + 1e-9, "{v}");
    }
    // A is inside B: negative; B outside A: positive.
    let sa = ab.signed.unwrap();
    assert_eq!(sa.fraction_inside, 1.0);
    assert!((sa.mean + ab.mean).abs() < 1e-12 && sa.max < 0.0);
    assert_eq!(ba.signed.unwrap().fraction_inside, 0.0);
    assert!(res.a_vertex.iter().all(|&d| d < 0.0) && res.a_vertex.len() == a.n_vertices());
    assert!(res.b_vertex.as_ref().unwrap().iter().all(|&d| d > 0.0));
    assert_eq!(res.report.hausdorff, ab.max.max(ba.max));
    assert_eq!(ab.n_samples, a.n_vertices());

    // Face samples, unsigned, one direction.
    let opts = DistanceOptions {
        sampling: Sampling::VerticesAndFaces { spacing_mm: 0.1 },
        sign: SignMode::Unsigned,
        directions: Directions::AToB,
    };
    let res = mesh_distance(&a, &b, &opts).unwrap();
    assert!(res.report.b_to_a.is_none() && res.b_vertex.is_none());
    assert!(res.report.a_to_b.n_samples > 20 * a.n_vertices());
    // Face samples of A lie between r1 − s1 and r1.
    assert!(res.report.a_to_b.max <= r2 - r1 + s1 + 1e-9 && res.report.a_to_b.mean >= r2 - r1 - s2 - 1e-9);
    assert!(res.a_vertex.iter().all(|&d| d > 0.0));
}

#[test]
fn mesh_distance_rejects_empty_meshes_and_bad_spacing() {
    let a = icosphere(1.0, Point3::origin(), 0);
    let e = mesh_distance(&a, &TriMesh::default(), &DistanceOptions::default()).unwrap_err();
    assert!(e.to_string().contains("mesh B has no triangles"), "{e}");
    let opts =
        DistanceOptions { sampling: Sampling::VerticesAndFaces { spacing_mm: 0.0 }, ..Default::default() };
    assert!(mesh_distance(&a, &a, &opts).is_err());
}

// ---------------------------------------------------------------- self-intersections

#[test]
fn clean_closed_meshes_have_no_self_intersections() {
    let opts = SelfIntersectOptions { max_pairs: 10 };
    let s = self_intersections(&icosphere(10.0, Point3::origin(), 4), &opts);
    assert_eq!(s.count, 0);
    assert_eq!(self_intersections(&cuboid([0.0; 3], [1.0, 2.0, 3.0]), &opts).count, 0);
    // Unwelded (triangle soup): shared corners are recognised by position.
    let m = icosphere(10.0, Point3::origin(), 3);
    let mut p = Vec::new();
    let mut f = Vec::new();
    for t in 0..m.n_triangles() {
        let k = p.len() as u32;
        p.extend(m.triangle(t));
        f.push([k, k + 1, k + 2]);
    }
    assert_eq!(self_intersections(&TriMesh::new(p, f).unwrap(), &opts).count, 0);
}

#[test]
fn two_crossing_boxes_give_the_hand_counted_pairs() {
    // Box A = [0, 2]³; box B = [1, 3] × [1.1, 1.9] × [0.2, 0.9] pokes out through A's face x = 2.
    // In that face, B's cross-section (y ∈ [1.1, 1.9], z ∈ [0.2, 0.9]) lies strictly inside the
    // triangle y > z of A's split (diagonal y = z, triangle 10 = corners 1, 3, 7), and each of B's
    // eight side triangles crosses the plane x = 2. B's end faces and A's other faces do not meet.
    let mut m = cuboid([0.0; 3], [2.0; 3]);
    m.append(&cuboid([1.0, 1.1, 0.2], [3.0, 1.9, 0.9]));
    let s = self_intersections(&m, &SelfIntersectOptions { max_pairs: 100 });
    assert_eq!(s.count, 8);
    // B's side triangles are its faces z = lo (12, 13), z = hi (14, 15), y = lo (16, 17), y = hi (18, 19).
    let want: Vec<(u32, u32)> = (12..20).map(|j| (10, j)).collect();
    assert_eq!(s.first_pairs, want);
    let s = self_intersections(&m, &SelfIntersectOptions { max_pairs: 3 });
    assert_eq!((s.count, s.first_pairs.len()), (8, 3));
}

#[test]
fn coplanar_overlap_and_shared_edge_fold_are_detected() {
    // Two coplanar triangles overlapping, sharing no vertex.
    let p = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(2.0, 0.0, 0.0),
        Point3::new(0.0, 2.0, 0.0),
        Point3::new(0.5, 0.5, 0.0),
        Point3::new(3.0, 0.5, 0.0),
        Point3::new(0.5, 3.0, 0.0),
    ];
    let m = TriMesh::new(p.clone(), vec![[0, 1, 2], [3, 4, 5]]).unwrap();
    assert_eq!(self_intersections(&m, &SelfIntersectOptions::default()).first_pairs, vec![(0, 1)]);
    // Shared edge 0–1, the second triangle folded flat onto the first (same side of the edge).
    let p2 = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(2.0, 0.0, 0.0),
        Point3::new(0.0, 2.0, 0.0),
        Point3::new(1.5, 1.0, 0.0),
        Point3::new(1.0, -1.0, 0.0),
    ];
    let fold = TriMesh::new(p2.clone(), vec![[0, 1, 2], [1, 0, 3]]).unwrap();
    assert_eq!(self_intersections(&fold, &SelfIntersectOptions::default()).count, 1);
    // Unfolded (the other side of the edge): clean.
    let flat = TriMesh::new(p2, vec![[0, 1, 2], [1, 0, 4]]).unwrap();
    assert_eq!(self_intersections(&flat, &SelfIntersectOptions::default()).count, 0);
    // A duplicated face overlaps itself.
    let dup = TriMesh::new(p, vec![[0, 1, 2], [0, 2, 1]]).unwrap();
    assert_eq!(self_intersections(&dup, &SelfIntersectOptions::default()).count, 1);
}

#[test]
fn a_dent_pushed_through_the_far_side_intersects() {
    // Push one vertex of a sphere through to the other side: its fan now pierces the far wall.
    let mut m = icosphere(5.0, Point3::origin(), 2);
    let v0 = m.positions()[0];
    m.positions_mut()[0] = Point3::from(-v0.coords * 1.2);
    let s = self_intersections(&m, &SelfIntersectOptions { max_pairs: 1000 });
    assert!(s.count >= 5, "count {}", s.count);
    // Every reported pair involves a triangle of the moved vertex's fan.
    let fan: Vec<u32> =
        (0..m.n_triangles() as u32).filter(|&t| m.triangles()[t as usize].contains(&0)).collect();
    assert!(s.first_pairs.iter().all(|(i, j)| fan.contains(i) || fan.contains(j)));
}
