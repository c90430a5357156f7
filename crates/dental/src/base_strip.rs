//! The parts of a base that join the trimmed scan: the planar floor of the pockets between the cut
//! outline and its convex hull (the tongue space of a lower arch), floors of cut loops nested inside
//! the outline, the blending strip from the hull ring to the base's top rim (rows on rays from the
//! hull's centroid, zipped to the rim's corners), and the walls and bottom. All in the crown-up frame.
//! The method is described in [`crate::base`].

use crate::base_geom::{area2, convex_hull, cross, ear_clip, P2};
use crate::blend::{relax, MassSpringOptions, NodeMotion, RelaxReport, Spring};
use crate::DentalError;
use jawcad_core::{tol, Point3};
use std::collections::BTreeSet;

/// Positions and new triangles of the base under construction.
pub(crate) struct Builder {
    /// All positions (the trimmed scan's first).
    pub pos: Vec<Point3>,
    /// New triangles, oriented for a scan that traverses its outer cut loop counter-clockwise.
    pub tris: Vec<[u32; 3]>,
}

impl Builder {
    fn add(&mut self, p: Point3) -> u32 {
        self.pos.push(p);
        (self.pos.len() - 1) as u32
    }
    fn xy(&self, v: u32) -> P2 {
        let p = self.pos[v as usize];
        [p.x, p.y]
    }
}

/// Figures of the floors.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FloorReport {
    /// Pockets between the outer cut loop and its convex hull closed by a floor.
    pub pockets: usize,
    /// Cut loops nested inside the outer one closed by a floor.
    pub nested_loops: usize,
    /// Floor triangles.
    pub triangles: usize,
    /// Floor area (mm²).
    pub area_mm2: f64,
    /// Pockets whose outline folds over itself in the occlusal plane (an overhanging scan edge), so
    /// that no planar floor exists: left to the blending strip like a shallow stretch (the final
    /// check still verifies the model).
    pub folded_pockets: usize,
}

/// Closes the pockets of the outer loop `lccw` (counter-clockwise in xy) with floors (the pocket
/// polygon triangulated by ear clipping: planar where the pocket's boundary lies on the trim plane,
/// the bridge's points at heights interpolated between its ends) and returns the hull ring (vertex
/// ids, counter-clockwise).
pub(crate) fn hull_ring(
    b: &mut Builder,
    lccw: &[u32],
    target_mm: f64,
    depth_tol_mm: f64,
    floor: &mut FloorReport,
) -> Result<Vec<u32>, DentalError> {
    let n = lccw.len();
    let pts: Vec<P2> = lccw.iter().map(|&v| b.xy(v)).collect();
    let mut hull = convex_hull(&pts);
    if hull.len() < 3 {
        return Err(DentalError::Base { reason: "the cut outline is degenerate (collinear)".into() });
    }
    hull.sort_unstable();
    let mut ring = Vec::with_capacity(n);
    for k in 0..hull.len() {
        let ia = hull[k];
        let ib = if k + 1 < hull.len() { hull[k + 1] } else { hull[0] + n };
        let full: Vec<u32> = (ia..=ib).map(|i| lccw[i % n]).collect();
        // Split the path where it touches the hull edge (collinear points), so that no pocket
        // polygon touches itself.
        let (pa, pb) = (b.xy(full[0]), b.xy(full[full.len() - 1]));
        let len2 = dist2(pa, pb);
        let mut cuts = vec![0usize];
        for (k, &v) in full.iter().enumerate().take(full.len() - 1).skip(1) {
            let p = b.xy(v);
            let on = cross(pa, pb, p).abs() <= tol::PLANAR_COLLINEAR_REL * len2
                && (p[0] - pa[0]) * (pb[0] - pa[0]) + (p[1] - pa[1]) * (pb[1] - pa[1]) > 0.0
                && (p[0] - pb[0]) * (pa[0] - pb[0]) + (p[1] - pb[1]) * (pa[1] - pb[1]) > 0.0;
            if on {
                cuts.push(k);
            }
        }
        cuts.push(full.len() - 1);
        for w in cuts.windows(2) {
            pocket(b, &full[w[0]..=w[1]], target_mm, depth_tol_mm, floor, &mut ring)?;
        }
    }
    Ok(ring)
}

/// One stretch of the outer loop between two points of the hull: bridged by the ring when shallow,
/// else closed by a floor. Pushes the ring vertices of the stretch (all but its last point).
fn pocket(
    b: &mut Builder,
    path: &[u32],
    target_mm: f64,
    depth_tol_mm: f64,
    floor: &mut FloorReport,
    ring: &mut Vec<u32>,
) -> Result<(), DentalError> {
    if path.len() == 2 {
        ring.push(path[0]);
        return Ok(());
    }
    let (pa, pb) = (b.xy(path[0]), b.xy(path[path.len() - 1]));
    let (za, zb) = (b.pos[path[0] as usize].z, b.pos[path[path.len() - 1] as usize].z);
    let len = (pb[0] - pa[0]).hypot(pb[1] - pa[1]);
    let depth = path.iter().map(|&v| cross(pa, pb, b.xy(v)).abs() / len).fold(0.0f64, f64::max);
    if depth <= depth_tol_mm {
        ring.extend_from_slice(&path[..path.len() - 1]);
        return Ok(());
    }
    // A pocket: the polygon path + hull edge b → a, triangled by ear clipping; then the hull edge,
    // subdivided, is fanned from the apex of its triangle (clipping the subdivided edge directly
    // could leave a straight run as the last "triangle").
    let m = ((len / target_mm).ceil() as usize).max(1);
    let bridge: Vec<u32> = (1..m)
        .map(|s| {
            let t = s as f64 / m as f64;
            b.add(Point3::new(pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1]), za + t * (zb - za)))
        })
        .collect();
    let mut poly_ids: Vec<u32> = path.to_vec();
    let mut poly: Vec<P2> = poly_ids.iter().map(|&v| b.xy(v)).collect();
    if area2(&poly) < 0.0 {
        poly.reverse();
        poly_ids.reverse();
    }
    let Some(tri) = ear_clip(&poly) else {
        // No ear: the stretch folds over itself in projection. Bridge it with the ring like a
        // shallow one; the strip then joins it directly, and the finished model is verified.
        floor.folded_pockets += 1;
        ring.extend_from_slice(&path[..path.len() - 1]);
        return Ok(());
    };
    let (a_id, b_id) = (path[0], path[path.len() - 1]);
    let mut emit = |b: &mut Builder, p: u32, q: u32, r: u32| {
        floor.area_mm2 += cross(b.xy(p), b.xy(q), b.xy(r)) / 2.0;
        floor.triangles += 1;
        b.tris.push([p, q, r]);
    };
    for t in tri {
        let (p, q, r) = (poly_ids[t[0]], poly_ids[t[1]], poly_ids[t[2]]);
        // The triangle holding the hull edge (either direction): fan its apex over the bridge.
        let k = [(p, q, r), (q, r, p), (r, p, q)]
            .into_iter()
            .find(|&(u, v, _)| (u == a_id && v == b_id) || (u == b_id && v == a_id));
        match k {
            Some((u, v, apex)) if !bridge.is_empty() => {
                // u → v along the hull edge; bridge runs a → b.
                let mut run: Vec<u32> = Vec::with_capacity(bridge.len() + 2);
                run.push(u);
                if u == a_id {
                    run.extend(bridge.iter().copied());
                } else {
                    run.extend(bridge.iter().rev().copied());
                }
                run.push(v);
                for w in run.windows(2) {
                    emit(b, w[0], w[1], apex);
                }
            }
            _ => emit(b, p, q, r),
        }
    }
    floor.pockets += 1;
    ring.push(path[0]);
    ring.extend_from_slice(&bridge);
    Ok(())
}

/// Closes a cut loop nested inside the outer one with a planar floor, oriented against the scan's
/// traversal of the loop (`scan_loop` in the scan's order). Returns the triangles.
pub(crate) fn nested_floor(
    b: &Builder,
    scan_loop: &[u32],
    floor: &mut FloorReport,
) -> Result<Vec<[u32; 3]>, DentalError> {
    let mut ids: Vec<u32> = scan_loop.to_vec();
    let mut poly: Vec<P2> = ids.iter().map(|&v| b.xy(v)).collect();
    // The floor traverses the loop opposite to the scan: clip the counter-clockwise polygon, then
    // flip when that is the scan's own direction.
    let scan_ccw = area2(&poly) > 0.0;
    if !scan_ccw {
        ids.reverse();
        poly.reverse();
    }
    let tri = ear_clip(&poly).ok_or_else(|| DentalError::Base {
        reason: format!("a nested cut loop of {} points could not be closed", poly.len()),
    })?;
    floor.nested_loops += 1;
    let mut out = Vec::with_capacity(tri.len());
    for t in tri {
        floor.triangles += 1;
        floor.area_mm2 += cross(poly[t[0]], poly[t[1]], poly[t[2]]) / 2.0;
        let (p, q, r) = (ids[t[0]], ids[t[1]], ids[t[2]]);
        out.push(if scan_ccw { [p, r, q] } else { [p, q, r] });
    }
    Ok(out)
}

/// Figures of the blending strip.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StripReport {
    /// Rows of nodes between the hull ring (row 0) and the rim (last row), both included.
    pub rows: usize,
    /// Vertices of the hull ring.
    pub ring_vertices: usize,
    /// Vertices of the rim.
    pub rim_vertices: usize,
    /// Triangles of the strip.
    pub triangles: usize,
    /// Whether the nodes moved in 3-D (`true`) or, because a 3-D rest state folded the strip in the
    /// occlusal plane, along z only (`false`).
    pub relaxed_in_3d: bool,
    /// The relaxation.
    pub relax: RelaxReport,
}

/// The rim of the strip: vertex ids (counter-clockwise) and, per vertex, the outline edges it lies on.
pub(crate) struct Rim {
    pub ids: Vec<u32>,
    pub on_edges: Vec<Vec<usize>>,
}

/// Builds and relaxes the blending strip from `ring` (at the heights of its vertices, all above
/// `z_rim`) to the outline (z = `z_rim`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn strip(
    b: &mut Builder,
    ring: &[u32],
    outline: &[P2],
    z_rim: f64,
    target_mm: f64,
    max_rows: usize,
    ms: &MassSpringOptions,
) -> Result<(Rim, StripReport), DentalError> {
    let n = ring.len();
    let hp: Vec<P2> = ring.iter().map(|&v| b.xy(v)).collect();
    let z_top = ring.iter().map(|&v| b.pos[v as usize].z).fold(f64::NEG_INFINITY, f64::max);
    if ring.iter().any(|&v| b.pos[v as usize].z <= z_rim) {
        return Err(DentalError::Base { reason: "the scan's boundary reaches below the base's rim".into() });
    }
    // Area centroid of the ring polygon.
    let a2 = area2(&hp);
    if a2 <= 0.0 {
        return Err(DentalError::Base { reason: "the hull ring is not counter-clockwise".into() });
    }
    let (mut cx, mut cy) = (0.0, 0.0);
    for i in 0..n {
        let (p, q) = (hp[i], hp[(i + 1) % n]);
        let w = p[0] * q[1] - q[0] * p[1];
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    let c = [cx / (3.0 * a2), cy / (3.0 * a2)];
    // Angles must increase around the ring (star-shaped from c).
    let ang: Vec<f64> = hp.iter().map(|p| (p[1] - c[1]).atan2(p[0] - c[0])).collect();
    let mut turn = 0.0;
    for i in 0..n {
        let mut d = ang[(i + 1) % n] - ang[i];
        if d <= -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        if d <= 0.0 || d >= std::f64::consts::PI {
            return Err(DentalError::Base {
                reason: "the hull ring is not star-shaped about its centroid".into(),
            });
        }
        turn += d;
    }
    if (turn - std::f64::consts::TAU).abs() > std::f64::consts::PI {
        return Err(DentalError::Base {
            reason: "the hull ring winds more than once about its centroid".into(),
        });
    }
    // Outline edges as half-planes n·p ≤ d.
    let m = outline.len();
    let edges: Vec<(P2, f64)> = (0..m)
        .map(|k| {
            let (p, q) = (outline[k], outline[(k + 1) % m]);
            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
            let l = ex.hypot(ey);
            let nn = [ey / l, -ex / l];
            (nn, nn[0] * p[0] + nn[1] * p[1])
        })
        .collect();
    let ray_hit = |dir: P2| -> (P2, usize) {
        let mut best = (f64::INFINITY, 0usize);
        for (k, (nn, d)) in edges.iter().enumerate() {
            let den = nn[0] * dir[0] + nn[1] * dir[1];
            if den > 0.0 {
                let t = (d - (nn[0] * c[0] + nn[1] * c[1])) / den;
                if t < best.0 {
                    best = (t, k);
                }
            }
        }
        ([c[0] + best.0 * dir[0], c[1] + best.0 * dir[1]], best.1)
    };
    let mut q: Vec<P2> = Vec::with_capacity(n);
    let mut gap = 0.0f64;
    for p in &hp {
        let dir = [p[0] - c[0], p[1] - c[1]];
        let l = dir[0].hypot(dir[1]);
        let (h, _) = ray_hit([dir[0] / l, dir[1] / l]);
        let g = (h[0] - p[0]).hypot(h[1] - p[1]);
        let hit_l = (h[0] - c[0]).hypot(h[1] - c[1]);
        if hit_l <= l {
            return Err(DentalError::Base { reason: "the outline does not enclose the cut outline".into() });
        }
        gap = gap.max(g);
        q.push(h);
    }
    let rows = ((gap / target_mm).ceil() as usize).clamp(2, max_rows.max(2));
    // Node ids: row 0 = ring, rows 1..rows-1 new, last row = ray hits + outline corners.
    let mut row_ids: Vec<Vec<u32>> = vec![ring.to_vec()];
    for k in 1..rows {
        let t = k as f64 / rows as f64;
        let ids: Vec<u32> = (0..n)
            .map(|i| {
                let z0 = b.pos[ring[i] as usize].z;
                let z = z0 + t * (z_rim - z0);
                b.add(Point3::new(
                    hp[i][0] + t * (q[i][0] - hp[i][0]),
                    hp[i][1] + t * (q[i][1] - hp[i][1]),
                    z,
                ))
            })
            .collect();
        row_ids.push(ids);
    }
    // Last row: hits in ring order with the outline corners between, by angle.
    let corner_ang: Vec<f64> = outline.iter().map(|p| (p[1] - c[1]).atan2(p[0] - c[0])).collect();
    let mut rim_ids: Vec<u32> = Vec::new();
    let mut rim_pts: Vec<P2> = Vec::new();
    let mut hit_slot: Vec<usize> = Vec::with_capacity(n); // index in the rim of each ray hit
    for i in 0..n {
        hit_slot.push(rim_ids.len());
        rim_ids.push(b.add(Point3::new(q[i][0], q[i][1], z_rim)));
        rim_pts.push(q[i]);
        // Corners strictly between ray i and ray i+1 (angles measured from ray i).
        let (a0, mut a1) = (ang[i], ang[(i + 1) % n]);
        if a1 <= a0 {
            a1 += std::f64::consts::TAU;
        }
        let mut between: Vec<(f64, usize)> = Vec::new();
        for (k, &ca) in corner_ang.iter().enumerate() {
            let mut a = ca;
            while a <= a0 {
                a += std::f64::consts::TAU;
            }
            if a < a1 {
                between.push((a, k));
            }
        }
        between.sort_by(|x, y| x.0.total_cmp(&y.0));
        let next = q[(i + 1) % n];
        for (_, k) in between {
            let p = outline[k];
            let last = rim_pts[rim_pts.len() - 1];
            if (p[0] - last[0]).hypot(p[1] - last[1]) < tol::MIN_OUTPUT_EDGE_MM
                || (p[0] - next[0]).hypot(p[1] - next[1]) < tol::MIN_OUTPUT_EDGE_MM
            {
                continue;
            }
            rim_ids.push(b.add(Point3::new(p[0], p[1], z_rim)));
            rim_pts.push(p);
        }
    }
    let on_edges: Vec<Vec<usize>> = rim_pts
        .iter()
        .map(|p| {
            (0..m)
                .filter(|&k| {
                    (edges[k].0[0] * p[0] + edges[k].0[1] * p[1] - edges[k].1).abs() < tol::LENGTH_EPS_MM
                })
                .collect()
        })
        .collect();
    // Triangles.
    let t0 = b.tris.len();
    for k in 0..rows - 1 {
        let (r0, r1) = (&row_ids[k], &row_ids[k + 1]);
        for i in 0..n {
            let j = (i + 1) % n;
            let (a, bb, cc, d) = (r0[i], r0[j], r1[j], r1[i]);
            // Quad a, b (inner), c, d (outer); counter-clockwise is a, d, c, b seen from +z? The
            // ring runs counter-clockwise and the outer row lies outside, so (b, a, d) and (b, d, c)
            // are counter-clockwise.
            let d1 = dist2(b.xy(a), b.xy(cc));
            let d2 = dist2(b.xy(bb), b.xy(d));
            if d1 <= d2 {
                b.tris.push([bb, a, cc]);
                b.tris.push([a, d, cc]);
            } else {
                b.tris.push([bb, a, d]);
                b.tris.push([bb, d, cc]);
            }
        }
    }
    let inner = &row_ids[rows - 1];
    let nr = rim_ids.len();
    for i in 0..n {
        let j = (i + 1) % n;
        let (s0, s1) = (hit_slot[i], if j == 0 { nr } else { hit_slot[j] });
        // Fan from inner i over rim s0..=s1, then close with inner j.
        for s in s0..s1 {
            b.tris.push([inner[i], rim_ids[s], rim_ids[(s + 1) % nr]]);
        }
        b.tris.push([inner[j], inner[i], rim_ids[s1 % nr]]);
    }
    let strip_tris: Vec<[u32; 3]> = b.tris[t0..].to_vec();
    // Mass-spring relaxation: ring and rim fixed.
    let mut nodes: Vec<u32> = Vec::new();
    let mut motion: Vec<NodeMotion> = Vec::new();
    let mut local = std::collections::HashMap::new();
    let fixed: BTreeSet<u32> = ring.iter().chain(rim_ids.iter()).copied().collect();
    let mut edges_set: BTreeSet<(u32, u32)> = BTreeSet::new();
    for t in &strip_tris {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            edges_set.insert((u.min(v), u.max(v)));
        }
    }
    let mut id = |v: u32, nodes: &mut Vec<u32>, motion: &mut Vec<NodeMotion>| -> u32 {
        *local.entry(v).or_insert_with(|| {
            nodes.push(v);
            motion.push(if fixed.contains(&v) { NodeMotion::Fixed } else { NodeMotion::Free });
            (nodes.len() - 1) as u32
        })
    };
    let springs: Vec<Spring> = edges_set
        .iter()
        .map(|&(u, v)| Spring {
            a: id(u, &mut nodes, &mut motion),
            b: id(v, &mut nodes, &mut motion),
            rest_mm: 0.0,
        })
        .collect();
    let start: Vec<Point3> = nodes.iter().map(|&v| b.pos[v as usize]).collect();
    let mut x = start.clone();
    let mut rep = relax(&mut x, &springs, &motion, ms)?;
    let mut in_3d = true;
    let folded = |x: &[Point3], b: &Builder| {
        let map: std::collections::HashMap<u32, usize> =
            nodes.iter().enumerate().map(|(i, &v)| (v, i)).collect();
        let at = |v: u32| -> P2 {
            match map.get(&v) {
                Some(&i) => [x[i].x, x[i].y],
                None => b.xy(v),
            }
        };
        strip_tris.iter().any(|t| {
            let (p, q, r) = (at(t[0]), at(t[1]), at(t[2]));
            let a = cross(p, q, r);
            let l2 = dist2(p, q).max(dist2(q, r)).max(dist2(r, p));
            a <= tol::PLANAR_COLLINEAR_REL * l2
        }) || x.iter().zip(&motion).any(|(p, m)| *m != NodeMotion::Fixed && !(p.z < z_top && p.z > z_rim))
    };
    if folded(&x, b) {
        in_3d = false;
        x = start.clone();
        let mz: Vec<NodeMotion> = motion
            .iter()
            .map(|m| if *m == NodeMotion::Fixed { NodeMotion::Fixed } else { NodeMotion::AlongZ })
            .collect();
        rep = relax(&mut x, &springs, &mz, ms)?;
        if folded(&x, b) {
            return Err(DentalError::Base {
                reason: "the blending strip folds even when relaxed along z only".into(),
            });
        }
    }
    for (i, &v) in nodes.iter().enumerate() {
        b.pos[v as usize] = x[i];
    }
    let report = StripReport {
        rows: rows + 1,
        ring_vertices: n,
        rim_vertices: rim_ids.len(),
        triangles: strip_tris.len(),
        relaxed_in_3d: in_3d,
        relax: rep,
    };
    Ok((Rim { ids: rim_ids, on_edges }, report))
}

fn dist2(a: P2, b: P2) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Walls from the rim down to the bottom and the bottom itself. `bottom_z(y)` is the bottom plane's
/// height; the bottom outline is the rim moved out by `draft_out_mm` per facet (mitred at corners).
pub(crate) fn walls_and_bottom(
    b: &mut Builder,
    rim: &Rim,
    outline: &[P2],
    draft_out_mm: f64,
    bottom_z: &dyn Fn(f64) -> f64,
) {
    let m = outline.len();
    let normal = |k: usize| -> P2 {
        let (p, q) = (outline[k], outline[(k + 1) % m]);
        let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
        let l = ex.hypot(ey);
        [ey / l, -ex / l]
    };
    let nr = rim.ids.len();
    let mut bot = Vec::with_capacity(nr);
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in 0..nr {
        let p = b.xy(rim.ids[i]);
        let off = match rim.on_edges[i].as_slice() {
            [] => [0.0, 0.0],
            [k] => normal(*k),
            [k1, k2, ..] => {
                let (a, c) = (normal(*k1), normal(*k2));
                let den = 1.0 + a[0] * c[0] + a[1] * c[1];
                [(a[0] + c[0]) / den, (a[1] + c[1]) / den]
            }
        };
        let (x, y) = (p[0] + draft_out_mm * off[0], p[1] + draft_out_mm * off[1]);
        sx += x;
        sy += y;
        bot.push(b.add(Point3::new(x, y, bottom_z(y))));
    }
    for i in 0..nr {
        let j = (i + 1) % nr;
        let (ri, rj, bi, bj) = (rim.ids[i], rim.ids[j], bot[i], bot[j]);
        b.tris.push([ri, bi, rj]);
        b.tris.push([rj, bi, bj]);
    }
    let (cx, cy) = (sx / nr as f64, sy / nr as f64);
    let centre = b.add(Point3::new(cx, cy, bottom_z(cy)));
    for i in 0..nr {
        let j = (i + 1) % nr;
        b.tris.push([centre, bot[j], bot[i]]);
    }
}
