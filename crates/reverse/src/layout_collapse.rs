//! Collapse of short Voronoi arcs (see [`super`]): the quad of an arc much shorter than the seed
//! spacing is a thin diamond (its corners at the seeds nearly 0°, at the junctions nearly 180°), and
//! a junction near the segment between the arc's two seeds (a Delaunay angle near 90° opposite the
//! arc) gives a corner near 180°; both are collapsed.
//! Where four seeds are nearly cocircular, their tiles meet at two junctions a short arc apart;
//! collapsing the arc to one junction gives the four-valent layout vertex the configuration really
//! has. For the arc's quad `(a, c_keep, b, c_rm)` with `c_rm` a three-valent junction whose third
//! tile is `d`, the quad is removed, its halves join the quads beside it in tiles `a` and `b`, the
//! spokes `a → c_rm` and `b → c_rm` are removed (those quads take `a → c_keep` and `b → c_keep`
//! instead), and the spoke `d → c_rm` is extended along the arc to `c_keep`. Every quad stays a
//! disk bounded by its four sides, and every spoke stays a side of exactly two quads.

use crate::network::{LayoutEdge, LayoutQuad};
use jawcad_core::Point3;

/// The layout while it is being built.
pub(super) struct Draft {
    /// Mesh vertex of each layout vertex.
    pub corners: Vec<u32>,
    /// Spokes (`ends[0]` a seed, `ends[1]` a junction).
    pub edges: Vec<LayoutEdge>,
    /// Quads `(a, c1, b, c2)`.
    pub quads: Vec<LayoutQuad>,
    /// Arc of each quad, from its corner 1 to its corner 3 (mesh vertices).
    pub arcs: Vec<Vec<u32>>,
    /// Quad of each triangle.
    pub face_quad: Vec<u32>,
    /// Tile (seed layout vertex) of each triangle.
    pub face_tile: Vec<u32>,
    /// Quads whose corners a collapse moved (their arc no longer joins their corners 1 and 3).
    pub frozen: Vec<bool>,
}

/// Collapses the arcs whose quads have a mean seed-corner angle under `angle_deg`, most acute first,
/// at most one collapse per junction and per neighbouring quad. Returns the number of collapses.
pub(super) fn collapse_short_arcs(pos: &[Point3], d: &mut Draft, angle_deg: f64) -> usize {
    let nq = d.quads.len();
    let nv = d.corners.len();
    let ne = d.edges.len();
    let p = |v: u32| pos[d.corners[v as usize] as usize];
    let angle = |at: u32, x: u32, y: u32| (p(x) - p(at)).angle(&(p(y) - p(at))).to_degrees();
    // Badness: the mean seed angle, or twice the shortfall of the flatter junction's angle from
    // 180° (a junction nearly on the line between the seeds); the flatter junction goes first.
    let mut cand: Vec<(f64, usize, bool)> = (0..nq)
        .map(|q| {
            let c = d.quads[q].corners;
            let seed_mean = 0.5 * (angle(c[0], c[1], c[3]) + angle(c[2], c[3], c[1]));
            let (g1, g3) = (angle(c[1], c[2], c[0]), angle(c[3], c[0], c[2]));
            (seed_mean.min(2.0 * (180.0 - g1.max(g3))), q, g1 > g3)
        })
        .filter(|&(a, q, _)| a < angle_deg && !d.frozen[q])
        .collect();
    if cand.is_empty() {
        return 0;
    }
    cand.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    // Spokes at each layout vertex, quads of each spoke.
    let mut at: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (e, ed) in d.edges.iter().enumerate() {
        at[ed.ends[0] as usize].push(e as u32);
        at[ed.ends[1] as usize].push(e as u32);
    }
    let mut eq: Vec<Vec<u32>> = vec![Vec::new(); ne];
    for (q, qd) in d.quads.iter().enumerate() {
        for &(e, _) in &qd.sides {
            eq[e as usize].push(q as u32);
        }
    }
    let spoke = |at: &[Vec<u32>], edges: &[LayoutEdge], seed: u32, j: u32| -> Option<u32> {
        at[j as usize].iter().copied().find(|&e| edges[e as usize].ends[0] == seed)
    };
    let mut touched_v = vec![false; nv];
    let mut touched_q = vec![false; nq];
    let mut dead_q = vec![false; nq];
    let mut dead_e = vec![false; ne];
    let mut dead_v = vec![false; nv];
    let mut count = 0usize;
    for (_, q, c1_flatter) in cand {
        let [a, c1, b, c2] = d.quads[q].corners;
        if touched_q[q] || touched_v[c1 as usize] || touched_v[c2 as usize] {
            continue;
        }
        if at[a as usize].len() < 4 || at[b as usize].len() < 4 {
            continue;
        }
        // Remove the three-valent end whose third tile differs from the other end's.
        let third = |j: u32| -> Option<u32> {
            let e: Vec<u32> = at[j as usize]
                .iter()
                .map(|&e| d.edges[e as usize].ends[0])
                .filter(|&s| s != a && s != b)
                .collect();
            (at[j as usize].len() == 3 && e.len() == 1).then(|| e[0])
        };
        let others = |j: u32| -> Vec<u32> {
            at[j as usize]
                .iter()
                .map(|&e| d.edges[e as usize].ends[0])
                .filter(|&s| s != a && s != b)
                .collect()
        };
        let mut choice = None;
        let order = if c1_flatter { [(c1, c2), (c2, c1)] } else { [(c2, c1), (c1, c2)] };
        for (rm, keep) in order {
            if let Some(t) = third(rm) {
                if !others(keep).contains(&t) {
                    choice = Some((rm, keep, t));
                    break;
                }
            }
        }
        let Some((rm, keep, t)) = choice else { continue };
        let (Some(sa_rm), Some(sb_rm), Some(sa_keep), Some(sb_keep), Some(sd)) = (
            spoke(&at, &d.edges, a, rm),
            spoke(&at, &d.edges, b, rm),
            spoke(&at, &d.edges, a, keep),
            spoke(&at, &d.edges, b, keep),
            spoke(&at, &d.edges, t, rm),
        ) else {
            continue;
        };
        let other = |e: u32| eq[e as usize].iter().copied().find(|&x| x as usize != q);
        let (Some(qa), Some(qb)) = (other(sa_rm), other(sb_rm)) else { continue };
        if qa == qb || touched_q[qa as usize] || touched_q[qb as usize] {
            continue;
        }
        // Extend d's spoke along the arc from rm to keep.
        let mut arc = d.arcs[q].clone();
        if rm == c2 {
            arc.reverse();
        }
        d.edges[sd as usize].path.extend_from_slice(&arc[1..]);
        d.edges[sd as usize].ends[1] = keep;
        for (qq, s_rm, s_keep) in [(qa, sa_rm, sa_keep), (qb, sb_rm, sb_keep)] {
            let quad = &mut d.quads[qq as usize];
            for s in &mut quad.sides {
                if s.0 == s_rm {
                    s.0 = s_keep;
                }
            }
            for c in &mut quad.corners {
                if *c == rm {
                    *c = keep;
                }
            }
            for x in &mut eq[s_keep as usize] {
                if *x as usize == q {
                    *x = qq;
                }
            }
        }
        at[keep as usize].push(sd);
        at[rm as usize].clear();
        at[a as usize].retain(|&e| e != sa_rm);
        at[b as usize].retain(|&e| e != sb_rm);
        for f in 0..d.face_quad.len() {
            if d.face_quad[f] as usize == q {
                d.face_quad[f] = if d.face_tile[f] == a { qa } else { qb };
            }
        }
        dead_q[q] = true;
        dead_e[sa_rm as usize] = true;
        dead_e[sb_rm as usize] = true;
        dead_v[rm as usize] = true;
        for v in [c1, c2] {
            touched_v[v as usize] = true;
        }
        for x in [q as u32, qa, qb] {
            touched_q[x as usize] = true;
        }
        d.frozen[qa as usize] = true;
        d.frozen[qb as usize] = true;
        count += 1;
    }
    if count == 0 {
        return 0;
    }
    // Compact.
    let remap = |dead: &[bool]| -> Vec<u32> {
        let mut n = 0u32;
        dead.iter()
            .map(|&x| {
                if x {
                    u32::MAX
                } else {
                    n += 1;
                    n - 1
                }
            })
            .collect()
    };
    let (mq, me, mv) = (remap(&dead_q), remap(&dead_e), remap(&dead_v));
    let keep_by = |dead: &[bool], i: usize| !dead[i];
    d.corners = d.corners.iter().enumerate().filter(|(i, _)| keep_by(&dead_v, *i)).map(|(_, &c)| c).collect();
    d.edges = std::mem::take(&mut d.edges)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep_by(&dead_e, *i))
        .map(|(_, mut e)| {
            e.ends = e.ends.map(|v| mv[v as usize]);
            e
        })
        .collect();
    let quads = std::mem::take(&mut d.quads);
    let arcs = std::mem::take(&mut d.arcs);
    let frozen = std::mem::take(&mut d.frozen);
    for (i, ((mut qd, arc), fr)) in quads.into_iter().zip(arcs).zip(frozen).enumerate() {
        if dead_q[i] {
            continue;
        }
        qd.corners = qd.corners.map(|v| mv[v as usize]);
        qd.sides = qd.sides.map(|(e, r)| (me[e as usize], r));
        d.quads.push(qd);
        d.arcs.push(arc);
        d.frozen.push(fr);
    }
    for f in &mut d.face_quad {
        *f = mq[*f as usize];
    }
    count
}
