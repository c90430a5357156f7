//! Exact welding of triangle-soup corners (STL): corners whose coordinates are bit-identical become
//! one vertex, and vertices are numbered in order of first appearance in the file.
//!
//! Method: a direct-mapped cache of recent keys per chunk of corners filters the many repeats that
//! mesh locality gives (neighbouring triangles share corners); the remaining corners, which include
//! every key's first appearance, go through a radix-partitioned hash join (Manegold, Boncz & Kersten
//! 2000, "Optimizing main-memory join on modern hardware"; Balkesen et al. 2013): partitioned by the
//! top bits of a 64-bit hash, in parallel over contiguous chunks, then each partition deduplicated
//! with its own small, cache-resident open-addressing table, in parallel. Within a partition corners
//! are visited in ascending order, so each key's representative is its first appearance; cache hits
//! point at an earlier equal corner and are resolved by pointer jumping. The result is exact and the
//! same whatever the number of threads or chunks.

use rayon::prelude::*;

/// A corner's coordinates as raw bits (`-0.0` already folded onto `+0.0` by the caller).
pub(crate) trait WeldKey: Copy + Eq + Default + Send + Sync {
    /// A well-mixed 64-bit hash of the key.
    fn hash64(&self) -> u64;
}

#[inline(always)]
fn mix(mut z: u64) -> u64 {
    // The splitmix64 finaliser (Steele, Lea & Flood 2014).
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl WeldKey for [u32; 3] {
    #[inline(always)]
    fn hash64(&self) -> u64 {
        let a = self[0] as u64 | ((self[1] as u64) << 32);
        mix(a ^ mix(self[2] as u64 ^ 0x9e37_79b9_7f4a_7c15))
    }
}

impl WeldKey for [u64; 3] {
    #[inline(always)]
    fn hash64(&self) -> u64 {
        mix(self[0] ^ mix(self[1] ^ mix(self[2] ^ 0x9e37_79b9_7f4a_7c15)))
    }
}

/// The f32 bits of `x`, with `-0.0` folded onto `+0.0` (the same point).
#[inline(always)]
pub(crate) fn key_bits32(x: f32) -> u32 {
    let b = x.to_bits();
    if b == 0x8000_0000 {
        0
    } else {
        b
    }
}

/// The f64 bits of `x`, with `-0.0` folded onto `+0.0` (the same point).
#[inline(always)]
pub(crate) fn key_bits64(x: f64) -> u64 {
    let b = x.to_bits();
    if b == 0x8000_0000_0000_0000 {
        0
    } else {
        b
    }
}

/// The result of a weld.
pub(crate) struct Welded {
    /// For each vertex, the corner index of its first appearance (ascending).
    pub first_corner: Vec<u32>,
    /// The triangles: corners `3t, 3t+1, 3t+2` as vertex indices (a trailing partial triangle is
    /// dropped; STL always has whole triangles).
    pub triangles: Vec<[u32; 3]>,
}

const EMPTY: u32 = u32::MAX;
/// Entries of the per-chunk cache of recent keys (16 bytes each: 1 MiB, resident in L2).
const CACHE: usize = 1 << 16;
/// Marks a first appearance once its id is known; corner indices stay below it (callers check).
const FIRST: u32 = 1 << 31;

/// Welds `keys` (one per corner). Precondition: `keys.len() < 2^31`.
#[cfg(test)]
pub(crate) fn weld<K: WeldKey>(keys: &[K]) -> Welded {
    weld_with(keys.len(), |c| keys[c])
}

/// Welds `n` corners whose keys `key(c)` gives (called in ascending `c` within each chunk, so a
/// reader can decode its file on the fly). Precondition: `n < 2^31` (callers check).
pub(crate) fn weld_with<K: WeldKey>(n: usize, key: impl Fn(usize) -> K + Sync) -> Welded {
    debug_assert!(n < FIRST as usize);
    if n == 0 {
        return Welded { first_corner: Vec::new(), triangles: Vec::new() };
    }
    // Chunks are contiguous corner ranges; the output does not depend on their number.
    let nchunks = (n / (1 << 16)).clamp(1, 64);
    let chunk_len = n.div_ceil(nchunks);
    let nchunks = n.div_ceil(chunk_len);

    // Pass 1, per chunk: a small direct-mapped cache of recent keys catches most repeats (meshes
    // are written with locality: neighbouring triangles share corners). A hit points the corner at
    // an EARLIER equal corner of the same chunk; only misses, which include every key's first
    // appearance, go on to the exact hash join. Hits are resolved by pointer jumping in pass 4.
    let cache_len = chunk_len.next_power_of_two().clamp(64, CACHE);
    let mut rep = vec![0u32; n];
    let misses: Vec<Vec<(K, u32)>> = rep
        .par_chunks_mut(chunk_len)
        .enumerate()
        .map_init(
            || vec![(K::default(), EMPTY); cache_len],
            |cache, (ci, out)| {
                let base = ci * chunk_len;
                let mut miss = Vec::with_capacity(out.len() / 4);
                for (j, r) in out.iter_mut().enumerate() {
                    let c = base + j;
                    let k = key(c);
                    let e = &mut cache[(k.hash64() as usize) & (cache_len - 1)];
                    // The cache is reused across chunks in whatever order rayon runs them: only
                    // entries of this chunk, already visited (index in base..c), are valid.
                    if (base..c).contains(&(e.1 as usize)) && e.0 == k {
                        *r = e.1;
                    } else {
                        *e = (k, c as u32);
                        *r = c as u32;
                        miss.push((k, c as u32));
                    }
                }
                miss
            },
        )
        .collect();
    let n_miss: usize = misses.iter().map(Vec::len).sum();

    // Pass 2: partition the misses by the top bits of their hash (about 8 Ki per partition keeps
    // each table in L2), per chunk, keeping ascending corner order inside each part.
    let bits = ((n_miss / 8192).max(1).ilog2()).min(10);
    let np = 1usize << bits;
    let part_of = move |h: u64| if bits == 0 { 0 } else { (h >> (64 - bits)) as usize };
    struct ChunkParts<K> {
        items: Vec<(K, u32)>,
        offs: Vec<usize>,
    }
    let chunks: Vec<ChunkParts<K>> = misses
        .into_par_iter()
        .map(|miss| {
            let mut offs = vec![0usize; np + 1];
            let parts: Vec<u16> = miss.iter().map(|(k, _)| part_of(k.hash64()) as u16).collect();
            for &p in &parts {
                offs[p as usize + 1] += 1;
            }
            for p in 0..np {
                offs[p + 1] += offs[p];
            }
            let mut cursor = offs.clone();
            let mut items = vec![(K::default(), 0u32); miss.len()];
            for (it, &p) in miss.into_iter().zip(&parts) {
                let slot = &mut cursor[p as usize];
                items[*slot] = it;
                *slot += 1;
            }
            ChunkParts { items, offs }
        })
        .collect();

    // Pass 3, per partition: the representative (first corner) of each member, in member order.
    let reps: Vec<Vec<u32>> = (0..np)
        .into_par_iter()
        .map_init(Vec::new, |table: &mut Vec<(K, u32)>, p| {
            let total: usize = chunks.iter().map(|c| c.offs[p + 1] - c.offs[p]).sum();
            let mut cap = (2 * total).next_power_of_two().max(64);
            table.clear();
            table.resize(cap, (K::default(), EMPTY));
            let mut used = 0usize;
            let mut out = Vec::with_capacity(total);
            for c in &chunks {
                for &(k, idx) in &c.items[c.offs[p]..c.offs[p + 1]] {
                    if 2 * (used + 1) > cap {
                        cap *= 2;
                        let old = std::mem::replace(table, vec![(K::default(), EMPTY); cap]);
                        for e in old.into_iter().filter(|e| e.1 != EMPTY) {
                            let mut s = (e.0.hash64() as usize) & (cap - 1);
                            while table[s].1 != EMPTY {
                                s = (s + 1) & (cap - 1);
                            }
                            table[s] = e;
                        }
                    }
                    let mask = cap - 1;
                    let mut s = (k.hash64() as usize) & mask;
                    loop {
                        let e = &mut table[s];
                        if e.1 == EMPTY {
                            *e = (k, idx);
                            used += 1;
                            out.push(idx);
                            break;
                        }
                        if e.0 == k {
                            out.push(e.1);
                            break;
                        }
                        s = (s + 1) & mask;
                    }
                }
            }
            out
        })
        .collect();

    // Where chunk `ci`'s members start inside each partition's output.
    let mut starts = vec![0usize; nchunks * np];
    let mut run = vec![0usize; np];
    for (ci, c) in chunks.iter().enumerate() {
        for p in 0..np {
            starts[ci * np + p] = run[p];
            run[p] += c.offs[p + 1] - c.offs[p];
        }
    }

    // Pass 4, per chunk: misses take their first appearance from the join; then, in ascending
    // order, each hit takes the (already final) representative of the earlier corner it points at,
    // which lies in the same chunk.
    rep.par_chunks_mut(chunk_len).enumerate().for_each(|(ci, out)| {
        let base = ci * chunk_len;
        let c = &chunks[ci];
        for p in 0..np {
            let items = &c.items[c.offs[p]..c.offs[p + 1]];
            let s = starts[ci * np + p];
            for (it, &r) in items.iter().zip(&reps[p][s..s + items.len()]) {
                out[it.1 as usize - base] = r;
            }
        }
        for j in 0..out.len() {
            let r = out[j] as usize;
            if r >= base && r < base + j {
                out[j] = out[r - base];
            }
        }
    });
    drop(chunks);
    drop(reps);

    // Vertex ids in order of first appearance: a parallel prefix sum over chunks. A first
    // appearance (rep[c] == c) is overwritten in place by its vertex id with the top bit set.
    let firsts: Vec<Vec<u32>> = rep
        .par_chunks(chunk_len)
        .enumerate()
        .map(|(ci, r)| {
            let base = ci * chunk_len;
            r.iter()
                .enumerate()
                .filter(|&(j, &rv)| rv as usize == base + j)
                .map(|(j, _)| (base + j) as u32)
                .collect()
        })
        .collect();
    let mut offsets = Vec::with_capacity(nchunks);
    let mut acc = 0u32;
    for f in &firsts {
        offsets.push(acc);
        acc += f.len() as u32;
    }
    rep.par_chunks_mut(chunk_len).enumerate().for_each(|(ci, out)| {
        let base = ci * chunk_len;
        for (k, &c) in firsts[ci].iter().enumerate() {
            out[c as usize - base] = (offsets[ci] + k as u32) | FIRST;
        }
    });
    let id = |r: u32| if r & FIRST != 0 { r & !FIRST } else { rep[r as usize] & !FIRST };
    let triangles: Vec<[u32; 3]> = rep.par_chunks_exact(3).map(|c| [id(c[0]), id(c[1]), id(c[2])]).collect();
    let first_corner = firsts.concat();
    Welded { first_corner, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The obvious serial weld, as an independent reference.
    fn reference(keys: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
        let mut map = std::collections::HashMap::new();
        let mut first = Vec::new();
        let voc = keys
            .iter()
            .enumerate()
            .map(|(c, k)| {
                *map.entry(*k).or_insert_with(|| {
                    first.push(c as u32);
                    first.len() as u32 - 1
                })
            })
            .collect();
        (first, voc)
    }

    #[test]
    fn partitioned_weld_matches_serial_hash_map_weld() {
        // Pseudo-random keys from a small alphabet so that many repeat, across many partitions.
        let mut s = 12345u64;
        let keys: Vec<[u32; 3]> = (0..300_000 * 3)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let v = (s >> 33) % 40_000;
                [v as u32, (v * 7) as u32, 3]
            })
            .collect();
        let w = weld(&keys);
        let (first, voc) = reference(&keys);
        assert_eq!(w.first_corner, first);
        assert_eq!(w.triangles.concat(), voc);
        // Strong locality (most corners hit the cache of recent keys), across chunk boundaries.
        let local: Vec<[u32; 3]> =
            (0..600_000u32).map(|c| [(c / 3 + (c % 3) * 1200) / 2, 0, (c / 3000) % 2]).collect();
        let wl = weld(&local);
        let (first_l, voc_l) = reference(&local);
        assert_eq!(wl.first_corner, first_l);
        assert_eq!(wl.triangles.concat(), voc_l);
        // The same result on one thread as on several.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let w1 = pool.install(|| weld(&keys));
        assert_eq!((w1.first_corner, w1.triangles), (w.first_corner, w.triangles));
        // All distinct: the tables must grow.
        let distinct: Vec<[u32; 3]> = (0..300_000u32).map(|i| [i, i ^ 5, 1]).collect();
        let w = weld(&distinct);
        assert_eq!(w.first_corner.len(), 300_000);
        assert!(w.triangles.concat().iter().enumerate().all(|(i, &v)| v as usize == i));
    }
}
