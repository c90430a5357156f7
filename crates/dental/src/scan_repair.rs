//! Repair of an arch scan: loose fragments removed, small holes and bubbles filled, the open bottom
//! of the scan left alone.
//!
//! Method, in this order:
//! 1. **Fragments**: edge-connected components ([`jawcad_mesh::components`]); a component with less
//!    than `min_fragment_area_mm2` of area or fewer than `min_fragment_vertices` vertices is removed,
//!    except the largest one (by area), which is always kept.
//! 2. **Bubbles** (small pits in the plaster surface: closed dimples with no boundary), found by a
//!    rolling-ball test, a discrete form of the surface's morphological closing: a ball of radius
//!    `ρ = bubble_ball_radius_mm` rolled over the outside can touch vertex `v` only where the ball
//!    tangent to the surface at `v` (centre `v + ρ n_v`, `n_v` the angle-weighted vertex normal,
//!    Thürmer & Wüthrich 1998) holds no surface point; a vertex whose tangent ball, shrunk by
//!    `ball_slack` (discretisation), contains a surface point (BVH closest point) lies in a
//!    concavity narrower than the ball. Such vertices are grouped by mesh edges; a group is a bubble
//!    when it touches no boundary, the bounding-box diagonals of the group and of its rim (the
//!    vertices of its triangles outside it) are at most `max_bubble_diameter_mm` (a long groove,
//!    such as an embrasure between crowns, is longer; the untouched spots along a concave crease
//!    where a crown wall meets the gingiva have rims reaching up the wall), and the rim is nearly
//!    flat: no rim normal (from the triangles outside the group) more than
//!    `max_rim_normal_spread_deg` from the rim's mean normal. Each bubble's triangles (all triangles
//!    with a corner in the group) are cut out, leaving a hole.
//! 3. **Holes**: boundary loops ([`jawcad_mesh::topology::EdgeTopology::boundary_loops`]). The loop
//!    with the longest perimeter is the scan's **open bottom** and is never filled; a bubble's hole
//!    is always filled; any other loop is filled when its diameter (largest distance between two of
//!    its vertices) is at most `max_hole_diameter_mm`, and left open otherwise (reported). Filling is
//!    Liepa's (2003) hole filler with thin-plate fairing ([`jawcad_mesh::holefill::fill_hole`]).
//!
//! Coordinates are those of the scan (mm); the output keeps the input's vertices that remain used,
//! in their order, followed by the patches' new vertices.

use crate::DentalError;
use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::components::components;
use jawcad_mesh::holefill::{fill_hole, loop_diameter, HoleFillOptions};
use jawcad_mesh::normals::angle_weighted_vertex_normals;
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use serde::Serialize;

/// Options of [`repair_scan`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScanRepairOptions {
    /// Components with less area are removed (mm²). Default 5.
    pub min_fragment_area_mm2: f64,
    /// Components with fewer vertices are removed. Default 50.
    pub min_fragment_vertices: usize,
    /// Holes up to this diameter are filled (mm). Default 5.
    pub max_hole_diameter_mm: f64,
    /// Radius of the rolling ball of the bubble test (mm); pits narrower than the ball are found.
    /// 0 disables bubble filling. Default 0.8.
    pub bubble_ball_radius_mm: f64,
    /// Fraction by which the tangent ball is shrunk before testing (discretisation of the
    /// surface and its normals). Default 0.1.
    pub ball_slack: f64,
    /// Largest bubble, as the bounding-box diagonal of its untouched vertices (mm). Default 2.
    pub max_bubble_diameter_mm: f64,
    /// Largest angle between a rim vertex's normal and the mean rim normal of a bubble (degrees):
    /// a pit in a smooth surface has a nearly flat rim, while the untouched spots along a concave
    /// crease (a crown meeting the gingiva) have rims on two faces at an angle. Default 30.
    pub max_rim_normal_spread_deg: f64,
    /// The hole filler's options.
    pub hole_fill: HoleFillOptions,
}

impl Default for ScanRepairOptions {
    fn default() -> Self {
        ScanRepairOptions {
            min_fragment_area_mm2: 5.0,
            min_fragment_vertices: 50,
            max_hole_diameter_mm: 5.0,
            bubble_ball_radius_mm: 0.8,
            ball_slack: 0.1,
            max_bubble_diameter_mm: 2.0,
            max_rim_normal_spread_deg: 30.0,
            hole_fill: HoleFillOptions::default(),
        }
    }
}

/// A removed fragment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fragment {
    /// Its triangles.
    pub triangles: usize,
    /// Its vertices.
    pub vertices: usize,
    /// Its area (mm²).
    pub area_mm2: f64,
    /// The centroid of its vertices (mm).
    pub centroid: Point3,
}

/// A hole (boundary loop), filled or left open.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Hole {
    /// Vertices on its boundary.
    pub boundary_vertices: usize,
    /// Largest distance between two boundary vertices (mm).
    pub diameter_mm: f64,
    /// Perimeter (mm).
    pub perimeter_mm: f64,
    /// The centroid of its boundary vertices (mm).
    pub centroid: Point3,
    /// Area of the patch that filled it (mm²); 0 when left open.
    pub patch_area_mm2: f64,
    /// Triangles of the patch; 0 when left open.
    pub patch_triangles: usize,
    /// Why it was left open (`None` when filled).
    pub left_open: Option<String>,
}

impl Hole {
    /// A boundary loop's figures, with no patch yet.
    fn of_loop(positions: &[Point3], l: &[u32], perimeter_mm: f64, left_open: Option<String>) -> Hole {
        Hole {
            boundary_vertices: l.len(),
            diameter_mm: loop_diameter(positions, l),
            perimeter_mm,
            centroid: centroid(positions, l),
            patch_area_mm2: 0.0,
            patch_triangles: 0,
            left_open,
        }
    }
}

/// A bubble that was cut out and filled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bubble {
    /// Vertices the rolling ball could not touch.
    pub untouched_vertices: usize,
    /// Bounding-box diagonal of those vertices (mm).
    pub diameter_mm: f64,
    /// The centroid of those vertices (mm).
    pub centroid: Point3,
    /// Triangles cut out.
    pub removed_triangles: usize,
    /// Area cut out (mm²).
    pub removed_area_mm2: f64,
    /// Area of the patch that replaced it (mm²).
    pub patch_area_mm2: f64,
}

/// What [`repair_scan`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScanRepairReport {
    /// Boundary loops of the input.
    pub boundary_loops_before: usize,
    /// Boundary loops of the output.
    pub boundary_loops_after: usize,
    /// Fragments removed.
    pub fragments_removed: Vec<Fragment>,
    /// Bubbles cut out and filled.
    pub bubbles: Vec<Bubble>,
    /// Holes filled (bubbles' holes not included).
    pub holes_filled: Vec<Hole>,
    /// Holes left open, the open bottom first.
    pub holes_left_open: Vec<Hole>,
}

/// Repairs a scan (see the module documentation).
pub fn repair_scan(
    mesh: &TriMesh,
    opts: &ScanRepairOptions,
) -> Result<(TriMesh, ScanRepairReport), DentalError> {
    check_options(opts)?;
    if mesh.n_triangles() == 0 {
        return Err(DentalError::BadInput { what: "scan".into(), reason: "no triangles".into() });
    }
    let boundary_loops_before = EdgeTopology::new(mesh).boundary_loops(mesh).loops.len();
    let mut m = mesh.clone();

    // 1. Fragments.
    let comps = components(&m);
    let nc = comps.len();
    let mut area = vec![0.0f64; nc];
    let mut verts: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (t, tri) in m.triangles().iter().enumerate() {
        let c = comps.per_triangle[t];
        if c == jawcad_mesh::topology::NONE {
            continue;
        }
        area[c as usize] += 0.5 * m.face_normal_scaled(t).norm();
        verts[c as usize].extend_from_slice(tri);
    }
    for v in &mut verts {
        v.sort_unstable();
        v.dedup();
    }
    let largest = (0..nc).max_by(|&a, &b| area[a].total_cmp(&area[b]).then(b.cmp(&a)));
    let mut fragments_removed = Vec::new();
    let mut drop_comp = vec![false; nc];
    for c in 0..nc {
        if Some(c) != largest
            && (area[c] < opts.min_fragment_area_mm2 || verts[c].len() < opts.min_fragment_vertices)
        {
            drop_comp[c] = true;
            fragments_removed.push(Fragment {
                triangles: comps.triangle_counts[c],
                vertices: verts[c].len(),
                area_mm2: area[c],
                centroid: centroid(m.positions(), &verts[c]),
            });
        }
    }
    if !fragments_removed.is_empty() {
        let keep: Vec<bool> = comps
            .per_triangle
            .iter()
            .map(|&c| c != jawcad_mesh::topology::NONE && !drop_comp[c as usize])
            .collect();
        m.retain_triangles(&keep);
        m.remove_unreferenced_vertices();
    }

    // 2. Bubbles.
    let mut bubbles = Vec::new();
    let mut ring_of: Vec<u32> = Vec::new();
    if opts.bubble_ball_radius_mm > 0.0 {
        let found = find_bubbles(&m, opts);
        if !found.is_empty() {
            let nv = m.n_vertices();
            let mut in_bubble = vec![u32::MAX; nv];
            for (b, group) in found.iter().enumerate() {
                for &v in group {
                    in_bubble[v as usize] = b as u32;
                }
            }
            ring_of = vec![u32::MAX; nv];
            let mut removed_tris = vec![0usize; found.len()];
            let mut removed_area = vec![0.0f64; found.len()];
            let mut keep = vec![true; m.n_triangles()];
            for (t, tri) in m.triangles().iter().enumerate() {
                if let Some(&b) = tri.iter().map(|&v| &in_bubble[v as usize]).find(|&&b| b != u32::MAX) {
                    keep[t] = false;
                    removed_tris[b as usize] += 1;
                    removed_area[b as usize] += 0.5 * m.face_normal_scaled(t).norm();
                    for &v in tri {
                        if in_bubble[v as usize] == u32::MAX {
                            ring_of[v as usize] = b;
                        }
                    }
                }
            }
            for (b, group) in found.iter().enumerate() {
                bubbles.push(Bubble {
                    untouched_vertices: group.len(),
                    diameter_mm: bbox_diagonal(m.positions(), group),
                    centroid: centroid(m.positions(), group),
                    removed_triangles: removed_tris[b],
                    removed_area_mm2: removed_area[b],
                    patch_area_mm2: 0.0,
                });
            }
            m.retain_triangles(&keep);
        }
    }

    // 3. Holes.
    let loops = EdgeTopology::new(&m).boundary_loops(&m).loops;
    let perim: Vec<f64> = loops.iter().map(|l| perimeter(m.positions(), l)).collect();
    let bottom = (0..loops.len()).max_by(|&a, &b| perim[a].total_cmp(&perim[b]).then(b.cmp(&a)));
    let mut holes_filled = Vec::new();
    let mut holes_left_open = Vec::new();
    let mut to_fill: Vec<(usize, Option<u32>)> = Vec::new();
    for (k, l) in loops.iter().enumerate() {
        let bubble =
            l.iter().map(|&v| ring_of.get(v as usize).copied().unwrap_or(u32::MAX)).find(|&b| b != u32::MAX);
        let hole = |why: Option<String>| Hole::of_loop(m.positions(), l, perim[k], why);
        if Some(k) == bottom && bubble.is_none() {
            holes_left_open
                .insert(0, hole(Some("the open bottom of the scan (longest boundary loop)".into())));
        } else if bubble.is_some() {
            to_fill.push((k, bubble));
        } else {
            let d = loop_diameter(m.positions(), l);
            if d <= opts.max_hole_diameter_mm {
                to_fill.push((k, None));
            } else {
                holes_left_open.push(hole(Some(format!(
                    "diameter {d:.3} mm above the limit {:.3} mm",
                    opts.max_hole_diameter_mm
                ))));
            }
        }
    }
    for (k, bubble) in to_fill {
        let l = &loops[k];
        let mut h = Hole::of_loop(m.positions(), l, perim[k], None);
        match fill_hole(&mut m, l, &opts.hole_fill) {
            Ok(st) => {
                h.patch_area_mm2 = st.patch_area_mm2;
                h.patch_triangles = st.patch_triangles;
                match bubble {
                    Some(b) => bubbles[b as usize].patch_area_mm2 += st.patch_area_mm2,
                    None => holes_filled.push(h),
                }
            }
            Err(e) => {
                h.left_open = Some(format!("the hole filler refused it: {e}"));
                holes_left_open.push(h);
            }
        }
    }
    m.remove_unreferenced_vertices();
    let boundary_loops_after = EdgeTopology::new(&m).boundary_loops(&m).loops.len();
    let report = ScanRepairReport {
        boundary_loops_before,
        boundary_loops_after,
        fragments_removed,
        bubbles,
        holes_filled,
        holes_left_open,
    };
    Ok((m, report))
}

fn check_options(o: &ScanRepairOptions) -> Result<(), DentalError> {
    let bad =
        |name, value: f64, reason: &str| Err(DentalError::BadOption { name, value, reason: reason.into() });
    let lengths = [
        ("ScanRepairOptions::min_fragment_area_mm2", o.min_fragment_area_mm2, "non-negative, finite (mm²)"),
        ("ScanRepairOptions::max_hole_diameter_mm", o.max_hole_diameter_mm, "non-negative, finite (mm)"),
        ("ScanRepairOptions::bubble_ball_radius_mm", o.bubble_ball_radius_mm, "non-negative, finite (mm)"),
        ("ScanRepairOptions::max_bubble_diameter_mm", o.max_bubble_diameter_mm, "non-negative, finite (mm)"),
    ];
    for (name, v, reason) in lengths {
        if !(v >= 0.0 && v.is_finite()) {
            return bad(name, v, reason);
        }
    }
    if !(0.0..1.0).contains(&o.ball_slack) {
        return bad("ScanRepairOptions::ball_slack", o.ball_slack, "in [0, 1)");
    }
    if !(o.max_rim_normal_spread_deg >= 0.0 && o.max_rim_normal_spread_deg <= 180.0) {
        return bad(
            "ScanRepairOptions::max_rim_normal_spread_deg",
            o.max_rim_normal_spread_deg,
            "in [0, 180] degrees",
        );
    }
    Ok(())
}

/// The bubbles of `m`: groups of vertices the rolling ball cannot touch (see the module
/// documentation), each sorted, in order of their smallest vertex.
fn find_bubbles(m: &TriMesh, opts: &ScanRepairOptions) -> Vec<Vec<u32>> {
    let rho = opts.bubble_ball_radius_mm;
    let shrunk = rho * (1.0 - opts.ball_slack);
    let normals = angle_weighted_vertex_normals(m);
    let bvh = Bvh::build(m);
    let topo = EdgeTopology::new(m);
    let nv = m.n_vertices();
    let mut on_boundary = vec![false; nv];
    for e in topo.boundary_edges() {
        let [a, b] = topo.edges()[e as usize];
        on_boundary[a as usize] = true;
        on_boundary[b as usize] = true;
    }
    let untouched: Vec<bool> = (0..nv)
        .into_par_iter()
        .with_min_len(512)
        .map(|v| {
            let n: Vector3 = normals[v];
            if n.norm_squared() == 0.0 {
                return false;
            }
            let c = m.positions()[v] + rho * n;
            bvh.closest_point_within(&c, shrunk * shrunk).is_some()
        })
        .collect();
    // Group untouched vertices through mesh edges (union-find, smallest root).
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for &[a, b] in topo.edges() {
        if untouched[a as usize] && untouched[b as usize] {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                parent[hi as usize] = lo;
            }
        }
    }
    let mut groups: std::collections::BTreeMap<u32, Vec<u32>> = std::collections::BTreeMap::new();
    for v in 0..nv as u32 {
        if untouched[v as usize] {
            let r = find(&mut parent, v);
            groups.entry(r).or_default().push(v);
        }
    }
    // Vertex → triangles, to find each group's rim (the vertices of its triangles outside it) and
    // the rim's normals from the triangles outside the group only (the pit's walls would tilt them).
    let mut vt: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (t, tri) in m.triangles().iter().enumerate() {
        for &v in tri {
            vt[v as usize].push(t as u32);
        }
    }
    let outside_normal = |w: u32| {
        vt[w as usize]
            .iter()
            .filter(|&&t| m.triangles()[t as usize].iter().all(|&u| !untouched[u as usize]))
            .fold(Vector3::zeros(), |a, &t| a + m.face_normal_scaled(t as usize))
            .try_normalize(0.0)
            .unwrap_or_else(Vector3::zeros)
    };
    let cos_max = opts.max_rim_normal_spread_deg.to_radians().cos();
    groups
        .into_values()
        .filter(|g| {
            if g.iter().any(|&v| on_boundary[v as usize])
                || bbox_diagonal(m.positions(), g) > opts.max_bubble_diameter_mm
            {
                return false;
            }
            let mut rim: Vec<u32> = g
                .iter()
                .flat_map(|&v| vt[v as usize].iter())
                .flat_map(|&t| m.triangles()[t as usize])
                .filter(|&w| !untouched[w as usize])
                .collect();
            rim.sort_unstable();
            rim.dedup();
            // The cut (the group with its rim) must be small too: the spots along a crease between
            // a crown wall and the gingiva reach far up the wall through long, steep triangles.
            if bbox_diagonal(m.positions(), &rim) > opts.max_bubble_diameter_mm {
                return false;
            }
            let rn: Vec<Vector3> = rim.iter().map(|&w| outside_normal(w)).collect();
            let Some(mean) = rn.iter().fold(Vector3::zeros(), |a, n| a + n).try_normalize(0.0) else {
                return false;
            };
            rn.iter().all(|n| n.dot(&mean) >= cos_max)
        })
        .collect()
}

fn centroid(p: &[Point3], idx: &[u32]) -> Point3 {
    let s = idx.iter().fold(Vector3::zeros(), |a, &i| a + p[i as usize].coords);
    Point3::from(s / idx.len().max(1) as f64)
}

fn bbox_diagonal(p: &[Point3], idx: &[u32]) -> f64 {
    jawcad_core::Aabb::from_points(idx.iter().map(|&i| p[i as usize])).map_or(0.0, |b| b.diagonal())
}

fn perimeter(p: &[Point3], l: &[u32]) -> f64 {
    (0..l.len()).map(|i| (p[l[i] as usize] - p[l[(i + 1) % l.len()] as usize]).norm()).sum()
}
