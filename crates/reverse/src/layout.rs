//! Automatic quad layout of a closed triangle mesh: the patch structure of the NURBS reconstruction.
//!
//! Method (Eck, DeRose, Duchamp, Hoppe, Lounsbery & Stuetzle 1995, "Multiresolution analysis of
//! arbitrary meshes", SIGGRAPH, §3: Voronoi tiles and their repair; Eck & Hoppe 1996, "Automatic
//! reconstruction of B-spline surfaces of arbitrary topological type", for quads from the base
//! complex):
//!
//! 1. **Seeds**: farthest-point sampling on the mesh's edge graph (Dijkstra distances) of
//!    `n = area / (√3/2 · d²)` seeds, `d = 1.86 · patch_size_mm` (the spacing of a hexagonal packing
//!    whose diamonds below have area `patch_size_mm²`), then [`LayoutOptions::lloyd_iterations`]
//!    Lloyd steps towards a centroidal Voronoi tessellation (each seed moves to the tile vertex
//!    nearest the tile's area centroid). Every connected component gets at least four seeds (the
//!    fewest tiles of a closed surface with three neighbours each); vertices no triangle uses are
//!    ignored.
//! 2. **Tiles**: the geodesic Voronoi tiles of the seeds, computed face-wise (Dijkstra on the dual
//!    graph from the triangles around each seed), so every tile is a set of whole triangles.
//!    Repairs (Eck et al. §3.2), repeated until all hold: every tile contains its seed's whole fan,
//!    is a closed topological disk (one boundary loop passing each vertex once, Euler
//!    characteristic 1) and has at least three junctions (vertices where three or more tiles
//!    meet); no two tiles share two boundary arcs. A failing tile gets a new seed at its point
//!    farthest from its seed (a seed too close to another is dropped). Junctions where four or more
//!    tiles meet are kept: they become layout vertices of valence four or more, which the quads
//!    below handle as they are (Eck's split into three-valent junctions is needed only for the
//!    triangular base complex, not here).
//! 3. **Quads**: one quad per Voronoi arc, `(seed a, junction c1, seed b, junction c2)` — the
//!    diamond of the Delaunay edge `a b` whose diagonal is the arc. Its sides are *spokes*: within
//!    each tile, paths from the seed to every junction of the tile, the straight segments of a
//!    harmonic disk map of the tile traced back onto the mesh, edges being split where a segment
//!    crosses them (see `layout_spokes.rs`). The arcs themselves run inside the quads.
//!    **Collapses**: the quad of a very short arc is a thin diamond (seed corners near 0°), and a
//!    junction close to the segment between the arc's seeds (a Delaunay angle near 90° opposite
//!    the arc) gives a corner near 180°. Such arcs (mean seed angle, or twice the flatter junction's
//!    shortfall from 180°, under [`LayoutOptions::collapse_angle_deg`]) are collapsed to one
//!    junction of valence four where the neighbouring valences allow it (see `layout_collapse.rs`).
//! 4. **Clean-up for the parametrisation**: every edge inside a quad whose two ends lie on the
//!    quad's boundary is split at its midpoint, so that Floater's condition for a one-to-one map
//!    onto the unit square holds (no interior edge joining two points of one side).
//!
//! The seed count is then corrected once: collapses and irregular tiles give fewer quads per seed
//! than the hexagonal packing, so when the quad count misses `area / patch_size_mm²` by more than
//! 10 % the layout is rebuilt with the seed count scaled by the ratio (and kept if closer).
//!
//! If a stage fails (repairs do not converge, or a tile is too few triangles across), the mesh is
//! subdivided 1-to-4 (midpoints, geometry unchanged) and the layout restarts, at most
//! [`LayoutOptions::max_refinements`] times; the mesh is also subdivided up front while its mean
//! edge exceeds an eighth of the seed spacing. Without subdivision, the result's mesh is the input
//! with the inserted vertices appended (positions in the input's frame, mm) and the split
//! triangles' pieces appended after the input's triangles (whose slots keep one piece each); after
//! a subdivision it is the subdivided mesh, refined the same way. All steps are deterministic;
//! tiles are cut in parallel and merged in tile order.

#[path = "layout_collapse.rs"]
mod collapse;
#[path = "layout_harmonic.rs"]
pub(crate) mod harmonic;
#[path = "layout_spokes.rs"]
mod spokes;
#[path = "layout_voronoi.rs"]
mod voronoi;

use crate::network::{LayoutEdge, LayoutQuad, QuadLayout};
use crate::ReverseError;
use jawcad_core::Point3;
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;
use voronoi::{Defect, MeshAdj, Tile};

/// Ratio of the seed spacing to the quad side: a hexagonal packing of seeds `d` apart has Delaunay
/// diamonds of area `(√3/6)·d²`, which equals `patch_size²` for `d = (6/√3)^½ · patch_size`.
pub const SEED_SPACING_PER_PATCH: f64 = 1.861_209_718_204_198;

/// Options of [`quad_layout`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayoutOptions {
    /// Target side length of a quad (mm); quad area is about its square. Default 7 mm (the mandible
    /// paper's control spacing).
    pub patch_size_mm: f64,
    /// Lloyd relaxation steps of the seeds before the repairs. Default 4.
    pub lloyd_iterations: usize,
    /// Most repair rounds (each recomputes the tiles) before the mesh is refined. Default 100.
    pub max_repair_rounds: usize,
    /// Fraction of an edge within which a traced spoke follows the edge's end vertex instead of
    /// splitting the edge (avoids slivers). Default 0.2; accepted 0–0.45.
    pub snap_fraction: f64,
    /// Most 1-to-4 subdivisions of the mesh (up front and on failure). Default 3.
    pub max_refinements: u32,
    /// A Voronoi arc whose quad has a mean corner angle at its two seeds under this (degrees) is
    /// collapsed to one junction (see `layout_collapse.rs`); 0 disables. Default 40° (a regular
    /// hexagonal tiling gives 60°).
    pub collapse_angle_deg: f64,
}

impl Default for LayoutOptions {
    fn default() -> Self {
        LayoutOptions {
            patch_size_mm: 7.0,
            lloyd_iterations: 4,
            max_repair_rounds: 100,
            snap_fraction: 0.2,
            max_refinements: 3,
            collapse_angle_deg: 40.0,
        }
    }
}

/// What [`quad_layout`] did and how good the quads are.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LayoutReport {
    /// Quads.
    pub quads: usize,
    /// Seeds (tiles); the layout vertices at tile centres.
    pub seeds: usize,
    /// Junctions (Voronoi vertices); the other layout vertices.
    pub junctions: usize,
    /// Layout edges (spokes).
    pub edges: usize,
    /// Junctions where four or more tiles meet (layout vertices of valence ≥ 4 among junctions).
    pub junctions_valence_4_plus: usize,
    /// `V − E + F` of the layout (`2 − 2·genus` summed over components).
    pub euler_characteristic: i64,
    /// Seeds from the farthest-point sampling.
    pub seeds_sampled: usize,
    /// Repair rounds run (tile recomputations after the Lloyd steps).
    pub repair_rounds: usize,
    /// Seeds added by repairs.
    pub seeds_added: usize,
    /// Seeds dropped by repairs.
    pub seeds_dropped: usize,
    /// Short Voronoi arcs collapsed to one junction.
    pub arcs_collapsed: usize,
    /// 1-to-4 subdivisions of the mesh (up front and after failed attempts).
    pub subdivisions: u32,
    /// Why each failed attempt (before a subdivision) failed.
    pub failed_attempts: Vec<String>,
    /// Vertices inserted by spoke tracing and the parametrisation clean-up.
    pub vertices_inserted: usize,
    /// Triangles of the input mesh.
    pub triangles_in: usize,
    /// Triangles of the layout's mesh.
    pub triangles_out: usize,
    /// Smallest quad corner angle (degrees), between the chords to the two adjacent corners.
    pub corner_angle_min_deg: f64,
    /// Largest quad corner angle (degrees).
    pub corner_angle_max_deg: f64,
    /// Smallest angle (degrees) between the two sides leaving a quad corner, each side's direction
    /// taken to its point a quarter of its length along (closer to the patch's corner tangents than
    /// the chords where a quad wraps round a strongly curved region).
    pub side_angle_min_deg: f64,
    /// Largest such angle (degrees).
    pub side_angle_max_deg: f64,
    /// Quad corners with an angle (chords) under 30°.
    pub corners_below_30_deg: usize,
    /// Quad corners with an angle over 150°.
    pub corners_above_150_deg: usize,
    /// Mean side length (mm, along the side's path).
    pub side_mean_mm: f64,
    /// Mean aspect ratio (longest over shortest side) of the quads.
    pub aspect_mean: f64,
    /// Largest aspect ratio of a quad.
    pub aspect_max: f64,
    /// Wall-clock time (s).
    pub time_s: f64,
}

/// Quad layout of a closed, oriented, manifold triangle mesh of any genus (see the module docs).
///
/// Errors: [`ReverseError::BadMesh`] for an empty, open, non-manifold or inconsistently oriented
/// mesh or invalid options; [`ReverseError::Layout`] when the repairs and refinements do not give a
/// valid layout.
pub fn quad_layout(mesh: &TriMesh, opts: &LayoutOptions) -> Result<(QuadLayout, LayoutReport), ReverseError> {
    let clock = Instant::now();
    if !(opts.patch_size_mm.is_finite() && opts.patch_size_mm > 0.0) {
        return Err(ReverseError::BadMesh(format!(
            "LayoutOptions::patch_size_mm must be a positive length, got {}",
            opts.patch_size_mm
        )));
    }
    if !(0.0..=0.45).contains(&opts.snap_fraction) {
        return Err(ReverseError::BadMesh(format!(
            "LayoutOptions::snap_fraction must be between 0 and 0.45, got {}",
            opts.snap_fraction
        )));
    }
    check_closed(mesh)?;
    let area = mesh.area();
    let d = SEED_SPACING_PER_PATCH * opts.patch_size_mm;
    let hex = 0.5 * 3f64.sqrt() * d * d;
    let n_target = ((area / hex).round() as usize).max(4);
    let d_eff = (area / (n_target as f64 * 0.5 * 3f64.sqrt())).sqrt();
    let (mut pos, mut tris) = (mesh.positions().to_vec(), mesh.triangles().to_vec());
    let mut subdivisions = 0u32;
    while mean_edge(&pos, &tris) > d_eff / 8.0 && subdivisions < opts.max_refinements {
        (pos, tris) = subdivide(&pos, &tris);
        subdivisions += 1;
    }
    let mut failed_attempts = Vec::new();
    let target_quads = area / (opts.patch_size_mm * opts.patch_size_mm);
    loop {
        match build(&pos, &tris, opts, n_target) {
            Ok((mut layout, mut rep)) => {
                // Collapses and irregular tiles give fewer quads per seed than the hexagonal
                // packing; one rebuild with the seed count scaled by the shortfall corrects it.
                let ratio = target_quads / rep.quads.max(1) as f64;
                if !(0.9..=1.1).contains(&ratio) {
                    let n2 = ((n_target as f64 * ratio).round() as usize).max(4);
                    if let Ok((l2, r2)) = build(&pos, &tris, opts, n2) {
                        if (r2.quads as f64 - target_quads).abs() < (rep.quads as f64 - target_quads).abs() {
                            (layout, rep) = (l2, r2);
                        }
                    }
                }
                rep.subdivisions = subdivisions;
                rep.failed_attempts = failed_attempts;
                rep.triangles_in = mesh.n_triangles();
                rep.vertices_inserted = layout.mesh.n_vertices() - mesh.n_vertices();
                rep.time_s = clock.elapsed().as_secs_f64();
                return Ok((layout, rep));
            }
            Err(e) if subdivisions >= opts.max_refinements => {
                return Err(ReverseError::Layout(format!(
                    "{e} (after {subdivisions} subdivisions of the mesh; a smaller patch_size_mm or a finer mesh may help)"
                )))
            }
            Err(e) => {
                failed_attempts.push(e);
                (pos, tris) = subdivide(&pos, &tris);
                subdivisions += 1;
            }
        }
    }
}

/// Refuses meshes the method cannot take.
fn check_closed(mesh: &TriMesh) -> Result<(), ReverseError> {
    if mesh.is_empty() {
        return Err(ReverseError::BadMesh("the mesh has no triangles".into()));
    }
    let topo = EdgeTopology::new(mesh);
    let bad = |what: &str, n: usize| {
        Err(ReverseError::BadMesh(format!("the mesh has {n} {what}; the quad layout needs a closed, oriented, manifold mesh (run mesh repair)")))
    };
    if topo.index_degenerate_triangles() > 0 {
        return bad("triangles with a repeated vertex", topo.index_degenerate_triangles());
    }
    let n = topo.boundary_edges().len();
    if n > 0 {
        return bad("open (boundary) edges", n);
    }
    let n = topo.non_manifold_edges().len();
    if n > 0 {
        return bad("non-manifold edges", n);
    }
    let n = topo.inconsistent_edges().len();
    if n > 0 {
        return bad("inconsistently oriented edges", n);
    }
    let n = topo.non_manifold_vertices(mesh).len();
    if n > 0 {
        return bad("non-manifold vertices", n);
    }
    Ok(())
}

fn mean_edge(pos: &[Point3], tris: &[[u32; 3]]) -> f64 {
    let mut s = 0.0;
    for t in tris {
        for i in 0..3 {
            s += (pos[t[i] as usize] - pos[t[(i + 1) % 3] as usize]).norm();
        }
    }
    s / (3 * tris.len()).max(1) as f64
}

/// 1-to-4 midpoint subdivision (the surface is unchanged); new vertices in edge order.
fn subdivide(pos: &[Point3], tris: &[[u32; 3]]) -> (Vec<Point3>, Vec<[u32; 3]>) {
    let m = TriMesh::from_parts_trusted(pos.to_vec(), tris.to_vec());
    let topo = EdgeTopology::new(&m);
    let nv = pos.len() as u32;
    let mut p = pos.to_vec();
    p.extend(
        topo.edges()
            .iter()
            .map(|e| Point3::from((pos[e[0] as usize].coords + pos[e[1] as usize].coords) * 0.5)),
    );
    let mut f = Vec::with_capacity(tris.len() * 4);
    for (t, &[a, b, c]) in tris.iter().enumerate() {
        let [e0, e1, e2] = topo.triangle_edges()[t].map(|e| e + nv);
        f.extend_from_slice(&[[a, e0, e2], [b, e1, e0], [c, e2, e1], [e0, e1, e2]]);
    }
    (p, f)
}

/// One attempt on a fixed mesh.
fn build(
    pos0: &[Point3],
    tris0: &[[u32; 3]],
    opts: &LayoutOptions,
    n_target: usize,
) -> Result<(QuadLayout, LayoutReport), String> {
    let nv0 = pos0.len();
    let m0 = TriMesh::from_parts_trusted(pos0.to_vec(), tris0.to_vec());
    let topo = EdgeTopology::new(&m0);
    let adj = MeshAdj::new(pos0, tris0, &topo)?;
    let centroids: Vec<Point3> = tris0
        .iter()
        .map(|t| {
            Point3::from(
                (pos0[t[0] as usize].coords + pos0[t[1] as usize].coords + pos0[t[2] as usize].coords) / 3.0,
            )
        })
        .collect();
    let areas: Vec<f64> = (0..tris0.len()).map(|t| 0.5 * m0.face_normal_scaled(t).norm()).collect();
    let mut seeds = voronoi::farthest_point_seeds(&adj, nv0, n_target);
    let seeds_sampled = seeds.len();
    for _ in 0..opts.lloyd_iterations {
        let (label, _) = voronoi::face_voronoi(&adj, pos0, &centroids, &seeds);
        seeds = voronoi::lloyd_step(&adj, pos0, &centroids, &areas, &label, &seeds);
    }
    let (mut added, mut dropped, mut rounds) = (0usize, 0usize, 0usize);
    let tiles: Vec<Tile> = loop {
        let (label, dist) = voronoi::face_voronoi(&adj, pos0, &centroids, &seeds);
        rounds += 1;
        let defects = match voronoi::analyse(&adj, tris0, nv0, &label, &seeds) {
            Ok(tiles) => break tiles,
            Err(d) => d,
        };
        if rounds > opts.max_repair_rounds {
            let (k, what) = defects[0];
            return Err(format!(
                "the Voronoi tiles still fail after {} repair rounds (tile {k}: {what:?})",
                rounds - 1
            ));
        }
        // Farthest triangle of each tile.
        let mut far = vec![(-1.0f64, u32::MAX); seeds.len()];
        for (t, &k) in label.iter().enumerate() {
            if dist[t] > far[k as usize].0 {
                far[k as usize] = (dist[t], t as u32);
            }
        }
        let mut drop = vec![false; seeds.len()];
        let mut new: Vec<u32> = Vec::new();
        let mut last = u32::MAX;
        for &(k, what) in &defects {
            if k == last {
                continue;
            }
            last = k;
            if what == Defect::SeedNotInterior {
                // Keep at least four seeds in all.
                if seeds.len() > 4 + drop.iter().filter(|&&x| x).count() {
                    drop[k as usize] = true;
                }
            } else if far[k as usize].1 != u32::MAX {
                new.push(tris0[far[k as usize].1 as usize][0]);
            }
        }
        let before = seeds.len();
        let mut next: Vec<u32> = seeds.iter().zip(&drop).filter(|(_, &d)| !d).map(|(&s, _)| s).collect();
        dropped += before - next.len();
        for v in new {
            if !next.contains(&v) {
                next.push(v);
                added += 1;
            }
        }
        if next == seeds {
            let (k, what) = defects[0];
            return Err(format!(
                "the tile repairs made no progress (tile {k}: {what:?}, {} defects)",
                defects.len()
            ));
        }
        seeds = next;
    };
    let cuts: Vec<Result<spokes::TileCut, String>> =
        tiles.par_iter().map(|t| spokes::cut_tile(pos0, tris0, t, opts.snap_fraction)).collect();
    let cuts: Vec<spokes::TileCut> = cuts.into_iter().collect::<Result<_, _>>()?;
    assemble(pos0, tris0, &tiles, cuts, opts, seeds_sampled, rounds, added, dropped)
}

/// Merges the cut tiles into one mesh and the layout.
#[allow(clippy::too_many_arguments)]
fn assemble(
    pos0: &[Point3],
    tris0: &[[u32; 3]],
    tiles: &[Tile],
    cuts: Vec<spokes::TileCut>,
    opts: &LayoutOptions,
    seeds_sampled: usize,
    repair_rounds: usize,
    seeds_added: usize,
    seeds_dropped: usize,
) -> Result<(QuadLayout, LayoutReport), String> {
    let ns = tiles.len() as u32;
    let mut jverts: Vec<u32> = tiles.iter().flat_map(|t| t.junctions.iter().map(|&j| t.ring[j])).collect();
    jverts.sort_unstable();
    jverts.dedup();
    let jid = |v: u32| ns + jverts.binary_search(&v).map(|i| i as u32).unwrap_or(u32::MAX - ns);
    let mut corners: Vec<u32> = tiles.iter().map(|t| t.seed).collect();
    corners.extend_from_slice(&jverts);
    let mut pos = pos0.to_vec();
    let mut tris = tris0.to_vec();
    let mut edges: Vec<LayoutEdge> = Vec::new();
    let mut spoke_of: HashMap<(u32, u32), u32> = HashMap::new();
    let mut globals: Vec<Vec<u32>> = Vec::with_capacity(tiles.len());
    for (k, (tile, cut)) in tiles.iter().zip(&cuts).enumerate() {
        let base = pos.len() as u32;
        pos.extend_from_slice(&cut.new_pos);
        let n_old = cut.gmap.len() as u32;
        let g: Vec<u32> = (0..n_old + cut.new_pos.len() as u32)
            .map(|l| if l < n_old { cut.gmap[l as usize] } else { base + l - n_old })
            .collect();
        for (m, sp) in cut.spokes.iter().enumerate() {
            let c = tile.ring[tile.junctions[m]];
            spoke_of.insert((k as u32, c), edges.len() as u32);
            edges.push(LayoutEdge {
                ends: [k as u32, jid(c)],
                path: sp.iter().map(|&l| g[l as usize]).collect(),
            });
        }
        globals.push(g);
    }
    // Quads, one per arc, made from the tile of lower index.
    let mut quads: Vec<LayoutQuad> = Vec::new();
    let mut arcs: Vec<Vec<u32>> = Vec::new();
    let mut quad_of: HashMap<(u32, u32, u32), u32> = HashMap::new();
    let sp = |k: u32, c: u32| {
        spoke_of.get(&(k, c)).copied().ok_or_else(|| format!("no spoke from tile {k} to vertex {c}"))
    };
    for (a, tile) in tiles.iter().enumerate() {
        let a = a as u32;
        let kj = tile.junctions.len();
        for m in 0..kj {
            let c1 = tile.ring[tile.junctions[m]];
            let c2 = tile.ring[tile.junctions[(m + 1) % kj]];
            let b = tile.ring_nb[tile.junctions[m]];
            if b > a {
                let (s0, s1) = (tile.junctions[m], tile.junctions[(m + 1) % kj]);
                let n = tile.ring.len();
                let len = (s1 + n - s0) % n;
                arcs.push((0..=if len == 0 { n } else { len }).map(|i| tile.ring[(s0 + i) % n]).collect());
                quad_of.insert((a, b, c1), quads.len() as u32);
                quads.push(LayoutQuad {
                    corners: [a, jid(c1), b, jid(c2)],
                    sides: [(sp(a, c1)?, false), (sp(b, c1)?, true), (sp(b, c2)?, false), (sp(a, c2)?, true)],
                });
            }
        }
    }
    let mut face_quad = vec![u32::MAX; tris.len()];
    let mut face_tile = vec![u32::MAX; tris.len()];
    for (a, ((tile, cut), g)) in tiles.iter().zip(&cuts).zip(&globals).enumerate() {
        let a = a as u32;
        let kj = tile.junctions.len();
        let arc_quad: Vec<u32> = (0..kj)
            .map(|m| {
                let c1 = tile.ring[tile.junctions[m]];
                let c2 = tile.ring[tile.junctions[(m + 1) % kj]];
                let b = tile.ring_nb[tile.junctions[m]];
                let key = if b > a { (a, b, c1) } else { (b, a, c2) };
                quad_of
                    .get(&key)
                    .copied()
                    .ok_or_else(|| format!("tiles {a} and {b}: an arc seen from one side only"))
            })
            .collect::<Result<_, _>>()?;
        for (i, lt) in cut.tris.iter().enumerate() {
            let gt = lt.map(|l| g[l as usize]);
            let q = arc_quad[cut.sector[i] as usize];
            if i < tile.tris.len() {
                tris[tile.tris[i] as usize] = gt;
                face_quad[tile.tris[i] as usize] = q;
                face_tile[tile.tris[i] as usize] = a;
            } else {
                tris.push(gt);
                face_quad.push(q);
                face_tile.push(a);
            }
        }
    }
    if face_quad.contains(&u32::MAX) {
        return Err("a triangle in no quad".into());
    }
    let frozen = vec![false; quads.len()];
    let mut draft = collapse::Draft { corners, edges, quads, arcs, face_quad, face_tile, frozen };
    let mut collapsed = 0;
    if opts.collapse_angle_deg > 0.0 {
        // Each pass collapses at most one arc per junction and neighbouring quad; repeat until done.
        for _ in 0..8 {
            let n = collapse::collapse_short_arcs(&pos, &mut draft, opts.collapse_angle_deg);
            collapsed += n;
            if n == 0 {
                break;
            }
        }
    }
    let collapse::Draft { corners, edges, quads, mut face_quad, .. } = draft;
    split_chords(&mut pos, &mut tris, &mut face_quad, &edges)?;
    let layout =
        QuadLayout { mesh: TriMesh::from_parts_trusted(pos, tris), corners, edges, quads, face_quad };
    let mut report =
        measure(&layout, jverts.len() - collapsed, seeds_sampled, repair_rounds, seeds_added, seeds_dropped);
    report.arcs_collapsed = collapsed;
    Ok((layout, report))
}

/// Splits every edge inside a quad whose two ends lie on layout edges (Floater's condition).
fn split_chords(
    pos: &mut Vec<Point3>,
    tris: &mut Vec<[u32; 3]>,
    face_quad: &mut Vec<u32>,
    edges: &[LayoutEdge],
) -> Result<(), String> {
    let mut on = vec![false; pos.len()];
    let mut side_edges: Vec<(u32, u32)> = Vec::new();
    for e in edges {
        for w in e.path.windows(2) {
            side_edges.push((w[0].min(w[1]), w[0].max(w[1])));
        }
        for &v in &e.path {
            on[v as usize] = true;
        }
    }
    side_edges.sort_unstable();
    let mut cand: Vec<(u32, u32)> = Vec::new();
    for t in tris.iter() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if on[a as usize] && on[b as usize] {
                let e = (a.min(b), a.max(b));
                if side_edges.binary_search(&e).is_err() {
                    cand.push(e);
                }
            }
        }
    }
    cand.sort_unstable();
    cand.dedup();
    if cand.is_empty() {
        return Ok(());
    }
    let mut vt: Vec<Vec<u32>> = vec![Vec::new(); pos.len()];
    for (t, tr) in tris.iter().enumerate() {
        for &v in tr {
            vt[v as usize].push(t as u32);
        }
    }
    for (a, b) in cand {
        let both: Vec<u32> =
            vt[a as usize].iter().copied().filter(|&t| tris[t as usize].contains(&b)).collect();
        if both.len() != 2 || face_quad[both[0] as usize] != face_quad[both[1] as usize] {
            return Err(format!("edge {a}-{b} inside a quad is not shared by two triangles of that quad"));
        }
        let x = pos.len() as u32;
        pos.push(Point3::from((pos[a as usize].coords + pos[b as usize].coords) * 0.5));
        vt.push(Vec::new());
        for &t in &both {
            let tr = tris[t as usize];
            let i = tr.iter().position(|&v| v != a && v != b).unwrap_or(0);
            // Rotate so the third vertex comes first: (o, s, e) with the edge s -> e.
            let (o, s, e) = (tr[i], tr[(i + 1) % 3], tr[(i + 2) % 3]);
            let nt = tris.len() as u32;
            tris[t as usize] = [o, s, x];
            tris.push([o, x, e]);
            face_quad.push(face_quad[t as usize]);
            vt[e as usize].retain(|&u| u != t);
            vt[e as usize].push(nt);
            vt[o as usize].push(nt);
            vt[x as usize].push(t);
            vt[x as usize].push(nt);
        }
    }
    Ok(())
}

/// Shape figures of a finished layout.
fn measure(
    layout: &QuadLayout,
    junctions: usize,
    seeds_sampled: usize,
    repair_rounds: usize,
    seeds_added: usize,
    seeds_dropped: usize,
) -> LayoutReport {
    let pos = layout.mesh.positions();
    let plen = |path: &[u32]| -> f64 {
        path.windows(2).map(|w| (pos[w[1] as usize] - pos[w[0] as usize]).norm()).sum()
    };
    let elen: Vec<f64> = layout.edges.iter().map(|e| plen(&e.path)).collect();
    // The point a quarter of the way along a path from its start (or from its end).
    let quarter = |path: &[u32], from_end: bool| -> Point3 {
        let total = plen(path);
        let mut s = 0.0;
        let n = path.len();
        let at = |i: usize| pos[(if from_end { path[n - 1 - i] } else { path[i] }) as usize];
        for i in 1..n {
            let (a, b) = (at(i - 1), at(i));
            let l = (b - a).norm();
            if s + l >= 0.25 * total && l > 0.0 {
                return a + (b - a) * ((0.25 * total - s) / l);
            }
            s += l;
        }
        at(n - 1)
    };
    let (mut tmin, mut tmax) = (f64::INFINITY, 0.0f64);
    let (mut amin, mut amax) = (f64::INFINITY, 0.0f64);
    let (mut below, mut above) = (0usize, 0usize);
    let (mut asum, mut rmax, mut ssum) = (0.0, 0.0f64, 0.0);
    for q in &layout.quads {
        let p: Vec<Point3> = q.corners.iter().map(|&c| pos[layout.corners[c as usize] as usize]).collect();
        for k in 0..4 {
            let (u, v) = (p[(k + 1) % 4] - p[k], p[(k + 3) % 4] - p[k]);
            let ang = u.angle(&v).to_degrees();
            amin = amin.min(ang);
            amax = amax.max(ang);
            below += (ang < 30.0) as usize;
            above += (ang > 150.0) as usize;
        }
        for (k, &c) in p.iter().enumerate() {
            let (e1, r1) = q.sides[k];
            let (e0, r0) = q.sides[(k + 3) % 4];
            // Side k leaves corner k at its start; side k-1 arrives there at its end.
            let u = quarter(&layout.edges[e1 as usize].path, r1) - c;
            let v = quarter(&layout.edges[e0 as usize].path, !r0) - c;
            let ang = u.angle(&v).to_degrees();
            tmin = tmin.min(ang);
            tmax = tmax.max(ang);
        }
        let l: Vec<f64> = q.sides.iter().map(|s| elen[s.0 as usize]).collect();
        let (lo, hi) = l.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        let r = hi / lo.max(f64::MIN_POSITIVE);
        asum += r;
        rmax = rmax.max(r);
        ssum += l.iter().sum::<f64>();
    }
    let nq = layout.quads.len().max(1) as f64;
    let nseeds = layout.corners.len() - junctions;
    let mut val = vec![0u32; layout.corners.len()];
    for e in &layout.edges {
        val[e.ends[0] as usize] += 1;
        val[e.ends[1] as usize] += 1;
    }
    LayoutReport {
        quads: layout.quads.len(),
        seeds: nseeds,
        junctions,
        edges: layout.edges.len(),
        junctions_valence_4_plus: val[nseeds..].iter().filter(|&&v| v >= 4).count(),
        euler_characteristic: layout.corners.len() as i64 - layout.edges.len() as i64
            + layout.quads.len() as i64,
        seeds_sampled,
        repair_rounds,
        seeds_added,
        seeds_dropped,
        arcs_collapsed: 0,
        subdivisions: 0,
        failed_attempts: Vec::new(),
        vertices_inserted: 0,
        triangles_in: 0,
        triangles_out: layout.mesh.n_triangles(),
        corner_angle_min_deg: amin,
        corner_angle_max_deg: amax,
        side_angle_min_deg: tmin,
        side_angle_max_deg: tmax,
        corners_below_30_deg: below,
        corners_above_150_deg: above,
        side_mean_mm: ssum / (4.0 * nq),
        aspect_mean: asum / nq,
        aspect_max: rmax,
        time_s: 0.0,
    }
}
