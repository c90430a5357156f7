//! Seeds and geodesic Voronoi tiles of the quad layout (see the method in [`super`]).
//!
//! Distances: Dijkstra on the mesh's edge graph for the farthest-point sampling (Eldar et al. 1997,
//! "The farthest point strategy for progressive image sampling"; Peyré & Cohen 2006 on meshes), and
//! Dijkstra on the dual graph (triangle centroids, steps between neighbours) for the tiles, so that
//! every tile is a set of whole triangles and tile boundaries run along mesh edges. Lloyd's
//! relaxation (Lloyd 1982; Du, Faber & Gunzburger 1999, centroidal Voronoi tessellations) moves each
//! seed to the tile vertex nearest the tile's area centroid. The tile conditions are those of
//! Eck et al. 1995 §3.2, checked exactly on the combinatorics.

use jawcad_core::Point3;
use jawcad_mesh::topology::EdgeTopology;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Adjacency derived from a closed, oriented, manifold triangle mesh.
pub(super) struct MeshAdj {
    /// Triangle across edge slot `i` (`tri[i] -> tri[(i + 1) % 3]`).
    pub nb: Vec<[u32; 3]>,
    /// CSR offsets of [`MeshAdj::fan`].
    pub fan_start: Vec<u32>,
    /// Triangles around each vertex, counter-clockwise seen from outside.
    pub fan: Vec<u32>,
    /// CSR offsets of the vertex graph.
    pub vstart: Vec<u32>,
    /// Neighbouring vertices.
    pub vnbr: Vec<u32>,
    /// Lengths (mm) of the edges to [`MeshAdj::vnbr`].
    pub vlen: Vec<f64>,
}

impl MeshAdj {
    /// Builds the adjacency; errors name the first vertex whose fan is not a single disk.
    pub fn new(pos: &[Point3], tris: &[[u32; 3]], topo: &EdgeTopology) -> Result<Self, String> {
        let nv = pos.len();
        let nb = topo.triangle_neighbors();
        let mut cnt = vec![0u32; nv + 1];
        for t in tris {
            for &v in t {
                cnt[v as usize + 1] += 1;
            }
        }
        for i in 0..nv {
            cnt[i + 1] += cnt[i];
        }
        let mut inc = vec![0u32; cnt[nv] as usize];
        let mut fill = cnt.clone();
        for (ti, t) in tris.iter().enumerate() {
            for &v in t {
                inc[fill[v as usize] as usize] = ti as u32;
                fill[v as usize] += 1;
            }
        }
        // Order each fan by walking across the edge `tri[i+2] -> v` (counter-clockwise about v).
        let mut fan = vec![0u32; inc.len()];
        for v in 0..nv {
            let (s, e) = (cnt[v] as usize, cnt[v + 1] as usize);
            if s == e {
                continue;
            }
            let t0 = inc[s];
            let mut t = t0;
            let mut k = s;
            loop {
                if k >= e {
                    return Err(format!("vertex {v}: its triangles do not form one closed fan"));
                }
                fan[k] = t;
                k += 1;
                let tri = tris[t as usize];
                let i = tri.iter().position(|&x| x as usize == v).unwrap_or(0);
                t = nb[t as usize][(i + 2) % 3];
                if t == jawcad_mesh::topology::NONE {
                    return Err(format!("vertex {v} lies on an open edge"));
                }
                if t == t0 {
                    break;
                }
            }
            if k != e {
                return Err(format!("vertex {v}: its triangles form more than one fan"));
            }
        }
        let mut vstart = vec![0u32; nv + 1];
        for e in topo.edges() {
            vstart[e[0] as usize + 1] += 1;
            vstart[e[1] as usize + 1] += 1;
        }
        for i in 0..nv {
            vstart[i + 1] += vstart[i];
        }
        let mut vnbr = vec![0u32; vstart[nv] as usize];
        let mut vlen = vec![0.0f64; vnbr.len()];
        let mut fill = vstart.clone();
        for e in topo.edges() {
            let l = (pos[e[0] as usize] - pos[e[1] as usize]).norm();
            for (a, b) in [(e[0], e[1]), (e[1], e[0])] {
                let k = fill[a as usize] as usize;
                vnbr[k] = b;
                vlen[k] = l;
                fill[a as usize] += 1;
            }
        }
        Ok(MeshAdj { nb, fan_start: cnt, fan, vstart, vnbr, vlen })
    }

    /// The fan of vertex `v`.
    #[inline]
    pub fn fan(&self, v: u32) -> &[u32] {
        &self.fan[self.fan_start[v as usize] as usize..self.fan_start[v as usize + 1] as usize]
    }
}

#[inline]
fn key(d: f64) -> u64 {
    // Non-negative finite doubles order like their bit patterns.
    d.to_bits()
}

/// Lowers `dist` by a Dijkstra search on the vertex graph from `src`.
fn vertex_dijkstra(adj: &MeshAdj, src: u32, dist: &mut [f64], heap: &mut BinaryHeap<Reverse<(u64, u32)>>) {
    heap.clear();
    dist[src as usize] = 0.0;
    heap.push(Reverse((key(0.0), src)));
    while let Some(Reverse((dk, v))) = heap.pop() {
        let d = f64::from_bits(dk);
        if d > dist[v as usize] {
            continue;
        }
        for k in adj.vstart[v as usize] as usize..adj.vstart[v as usize + 1] as usize {
            let w = adj.vnbr[k];
            let nd = d + adj.vlen[k];
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                heap.push(Reverse((key(nd), w)));
            }
        }
    }
}

/// Farthest-point sampling of at least `n` seeds (one more wherever a component has none).
pub(super) fn farthest_point_seeds(adj: &MeshAdj, nv: usize, n: usize) -> Vec<u32> {
    let mut heap = BinaryHeap::new();
    let mut dist = vec![f64::INFINITY; nv];
    let Some(start) = (0..nv as u32).find(|&v| !adj.fan(v).is_empty()) else { return Vec::new() };
    vertex_dijkstra(adj, start, &mut dist, &mut heap);
    for (v, d) in dist.iter_mut().enumerate() {
        if !d.is_finite() && adj.fan(v as u32).is_empty() {
            *d = 0.0;
        }
    }
    let argmax = |dist: &[f64]| -> usize {
        let mut best = 0usize;
        for (i, &d) in dist.iter().enumerate() {
            if d > dist[best] {
                best = i;
            }
        }
        best
    };
    // Vertices no triangle uses are never seeds: their distance stays 0.
    let reset = |dist: &mut [f64]| {
        for (v, d) in dist.iter_mut().enumerate() {
            *d = if adj.fan(v as u32).is_empty() { 0.0 } else { f64::INFINITY };
        }
    };
    let first = argmax(&dist);
    reset(&mut dist);
    let mut seeds = vec![first as u32];
    vertex_dijkstra(adj, first as u32, &mut dist, &mut heap);
    loop {
        let b = argmax(&dist);
        if dist[b] == 0.0 || (seeds.len() >= n && dist[b].is_finite()) {
            break;
        }
        seeds.push(b as u32);
        vertex_dijkstra(adj, b as u32, &mut dist, &mut heap);
    }
    // A closed component needs at least four tiles with three neighbours each: top up small
    // components with their own farthest points.
    let comp = vertex_components(adj, nv);
    let ncomp = comp.iter().filter(|&&c| c != u32::MAX).max().map_or(0, |&c| c as usize + 1);
    let mut count = vec![0usize; ncomp];
    for &s in &seeds {
        count[comp[s as usize] as usize] += 1;
    }
    for (c, cnt) in count.iter_mut().enumerate() {
        while *cnt < 4 {
            let mut best: Option<usize> = None;
            for (v, &d) in dist.iter().enumerate() {
                if comp[v] == c as u32 && d > 0.0 && best.is_none_or(|b| d > dist[b]) {
                    best = Some(v);
                }
            }
            let Some(b) = best else { break };
            seeds.push(b as u32);
            vertex_dijkstra(adj, b as u32, &mut dist, &mut heap);
            *cnt += 1;
        }
    }
    seeds
}

/// Connected component of each vertex along edges (`u32::MAX` for vertices without edges).
fn vertex_components(adj: &MeshAdj, nv: usize) -> Vec<u32> {
    let mut comp = vec![u32::MAX; nv];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for v0 in 0..nv {
        if comp[v0] != u32::MAX || adj.vstart[v0] == adj.vstart[v0 + 1] {
            continue;
        }
        comp[v0] = next;
        stack.push(v0 as u32);
        while let Some(v) = stack.pop() {
            for k in adj.vstart[v as usize] as usize..adj.vstart[v as usize + 1] as usize {
                let w = adj.vnbr[k];
                if comp[w as usize] == u32::MAX {
                    comp[w as usize] = next;
                    stack.push(w);
                }
            }
        }
        next += 1;
    }
    comp
}

/// Face-based geodesic Voronoi tiles: the tile of each triangle and its distance (mm) from the
/// tile's seed. Sources are the triangles around each seed vertex.
pub(super) fn face_voronoi(
    adj: &MeshAdj,
    pos: &[Point3],
    centroids: &[Point3],
    seeds: &[u32],
) -> (Vec<u32>, Vec<f64>) {
    let nt = centroids.len();
    let mut label = vec![u32::MAX; nt];
    let mut dist = vec![f64::INFINITY; nt];
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
    for (k, &s) in seeds.iter().enumerate() {
        for &t in adj.fan(s) {
            let d = (centroids[t as usize] - pos[s as usize]).norm();
            if d < dist[t as usize] {
                dist[t as usize] = d;
                label[t as usize] = k as u32;
                heap.push(Reverse((key(d), t)));
            }
        }
    }
    while let Some(Reverse((dk, t))) = heap.pop() {
        let d = f64::from_bits(dk);
        if d > dist[t as usize] {
            continue;
        }
        for &u in &adj.nb[t as usize] {
            let nd = d + (centroids[u as usize] - centroids[t as usize]).norm();
            if nd < dist[u as usize] {
                dist[u as usize] = nd;
                label[u as usize] = label[t as usize];
                heap.push(Reverse((key(nd), u)));
            }
        }
    }
    (label, dist)
}

/// One Lloyd step: each seed moves to the vertex inside its tile (all its triangles in the tile)
/// nearest the tile's area-weighted centroid; a tile without inner vertices keeps its seed.
pub(super) fn lloyd_step(
    adj: &MeshAdj,
    pos: &[Point3],
    centroids: &[Point3],
    areas: &[f64],
    label: &[u32],
    seeds: &[u32],
) -> Vec<u32> {
    let ns = seeds.len();
    let mut acc = vec![(jawcad_core::Vector3::zeros(), 0.0f64); ns];
    for t in 0..label.len() {
        let k = label[t];
        if k != u32::MAX {
            acc[k as usize].0 += centroids[t].coords * areas[t];
            acc[k as usize].1 += areas[t];
        }
    }
    let target: Vec<Point3> =
        acc.iter().map(|(s, w)| if *w > 0.0 { Point3::from(s / *w) } else { Point3::origin() }).collect();
    let mut best: Vec<(f64, u32)> = seeds.iter().map(|&s| (f64::INFINITY, s)).collect();
    for (v, pv) in pos.iter().enumerate() {
        let f = adj.fan(v as u32);
        let Some(&t0) = f.first() else { continue };
        let k = label[t0 as usize];
        if k == u32::MAX || f.iter().any(|&t| label[t as usize] != k) {
            continue;
        }
        let d = (pv - target[k as usize]).norm_squared();
        if d < best[k as usize].0 {
            best[k as usize] = (d, v as u32);
        }
    }
    best.into_iter().map(|(_, v)| v).collect()
}

/// A valid tile: a closed disk of triangles around its seed with at least three neighbours.
#[derive(Debug, Clone)]
pub(super) struct Tile {
    /// Seed vertex.
    pub seed: u32,
    /// Triangles, increasing.
    pub tris: Vec<u32>,
    /// Boundary loop (tile on the left), starting at a junction.
    pub ring: Vec<u32>,
    /// Neighbouring tile across each ring edge `ring[i] -> ring[i + 1]`.
    pub ring_nb: Vec<u32>,
    /// Positions in `ring` of the junctions (vertices where three or more tiles meet), increasing.
    pub junctions: Vec<usize>,
}

/// Why a tile fails the conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Defect {
    /// Some triangle around the seed belongs to another tile.
    SeedNotInterior,
    /// The tile touches some vertex in two separate corners (its boundary is not a simple loop).
    Pinched,
    /// The tile is not a disk (several boundary loops or a handle).
    NotDisk,
    /// Fewer than three junctions on the boundary.
    FewNeighbours,
    /// Two boundary arcs with the same neighbour.
    SharedArcs,
}

/// Checks the tile conditions; returns the tiles when all hold, else the defects (tile, what).
pub(super) fn analyse(
    adj: &MeshAdj,
    tris: &[[u32; 3]],
    nv: usize,
    label: &[u32],
    seeds: &[u32],
) -> Result<Vec<Tile>, Vec<(u32, Defect)>> {
    let ns = seeds.len();
    let mut defects: Vec<(u32, Defect)> = Vec::new();
    // Triangles of each tile.
    let mut start = vec![0usize; ns + 1];
    for &k in label {
        start[k as usize + 1] += 1;
    }
    for i in 0..ns {
        start[i + 1] += start[i];
    }
    let mut by_tile = vec![0u32; label.len()];
    let mut fill = start.clone();
    for (t, &k) in label.iter().enumerate() {
        by_tile[fill[k as usize]] = t as u32;
        fill[k as usize] += 1;
    }
    for (k, &s) in seeds.iter().enumerate() {
        if adj.fan(s).iter().any(|&t| label[t as usize] != k as u32) {
            defects.push((k as u32, Defect::SeedNotInterior));
        }
    }
    // Fans: pinches and junctions.
    let mut junction = vec![false; nv];
    let mut runs: Vec<u32> = Vec::new();
    for (v, jv) in junction.iter_mut().enumerate() {
        let f = adj.fan(v as u32);
        let m = f.len();
        runs.clear();
        for i in 0..m {
            let l = label[f[i] as usize];
            if l != label[f[(i + m - 1) % m] as usize] {
                runs.push(l);
            }
        }
        *jv = runs.len() >= 3;
        runs.sort_unstable();
        for w in runs.windows(2) {
            if w[0] == w[1] {
                defects.push((w[0], Defect::Pinched));
            }
        }
    }
    // Boundary half-edges (tile, from, to, neighbour), sorted.
    let mut bhe: Vec<(u32, u32, u32, u32)> = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        let k = label[t];
        for i in 0..3 {
            let u = adj.nb[t][i];
            let l = label[u as usize];
            if l != k {
                bhe.push((k, tri[i], tri[(i + 1) % 3], l));
            }
        }
    }
    bhe.sort_unstable();
    let mut bstart = vec![0usize; ns + 1];
    for h in &bhe {
        bstart[h.0 as usize + 1] += 1;
    }
    for i in 0..ns {
        bstart[i + 1] += bstart[i];
    }
    let mut stamp = vec![u32::MAX; nv];
    let mut tiles = Vec::with_capacity(ns);
    for k in 0..ns {
        let seg = &bhe[bstart[k]..bstart[k + 1]];
        let ftris = &by_tile[start[k]..start[k + 1]];
        let mut nverts = 0usize;
        for &t in ftris {
            for &v in &tris[t as usize] {
                if stamp[v as usize] != k as u32 {
                    stamp[v as usize] = k as u32;
                    nverts += 1;
                }
            }
        }
        let (f, b) = (ftris.len(), seg.len());
        let chi = nverts as i64 - ((3 * f + b) / 2) as i64 + f as i64;
        if b == 0 || chi != 1 {
            defects.push((k as u32, Defect::NotDisk));
            continue;
        }
        // Walk the loop from the first half-edge.
        let mut ring = Vec::with_capacity(b);
        let mut ring_nb = Vec::with_capacity(b);
        let mut h = 0usize;
        let mut ok = true;
        for _ in 0..b {
            ring.push(seg[h].1);
            ring_nb.push(seg[h].3);
            let to = seg[h].2;
            match seg.binary_search_by_key(&to, |x| x.1) {
                Ok(n) => h = n,
                Err(_) => {
                    ok = false;
                    break;
                }
            }
            if h == 0 {
                break;
            }
        }
        if !ok || ring.len() != b || h != 0 {
            defects.push((k as u32, Defect::NotDisk));
            continue;
        }
        let Some(first) = ring.iter().position(|&v| junction[v as usize]) else {
            defects.push((k as u32, Defect::FewNeighbours));
            continue;
        };
        ring.rotate_left(first);
        ring_nb.rotate_left(first);
        let junctions: Vec<usize> = (0..b).filter(|&i| junction[ring[i] as usize]).collect();
        if junctions.len() < 3 {
            defects.push((k as u32, Defect::FewNeighbours));
            continue;
        }
        let mut nbs: Vec<u32> = junctions.iter().map(|&i| ring_nb[i]).collect();
        nbs.sort_unstable();
        if nbs.windows(2).any(|w| w[0] == w[1]) {
            defects.push((k as u32, Defect::SharedArcs));
            continue;
        }
        tiles.push(Tile { seed: seeds[k], tris: ftris.to_vec(), ring, ring_nb, junctions });
    }
    if defects.is_empty() {
        Ok(tiles)
    } else {
        defects.sort_unstable_by_key(|d| (d.0, d.1 as u8));
        defects.dedup();
        Err(defects)
    }
}
