//! Assembly of the reduced linear system `K_r u_r = f_r` with `K_r = TᵀKT + Σ k·c_r c_rᵀ` and
//! `f_r = Tᵀ(f − K u₀) + Σ k·g_r c_r` (constraint map from [`crate::constraints`], penalties
//! `½k(c·u − g)²` substituted through the same map), as a compressed sparse column matrix.
//!
//! Method: the standard direct-stiffness assembly (Hughes, *The Finite Element Method*, 2000,
//! §2.8) organised for speed and determinism: the sparsity pattern is built column by column in
//! parallel from the dof→element incidence; element matrices are computed in parallel in chunks;
//! each chunk is scattered in parallel over disjoint column ranges, every entry receiving its
//! contributions in element order — so the sums (and the result) are bitwise identical for any
//! thread count.

// Index loops over small fixed-size element arrays read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::constraints::DofMap;
use crate::element::{tet10_stiffness, tet4_stiffness};
use crate::{FeaError, Model, Penalty, TetOrder};
use jawcad_core::Point3;

/// Which triangle(s) of the symmetric matrix are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// Only entries with row ≤ column (what the Cholesky factorization reads).
    Upper,
    /// Both triangles (what the CG matrix–vector product reads).
    Full,
}

/// The reduced system in compressed sparse column form (rows sorted within each column).
#[derive(Debug, Clone)]
pub struct ReducedSystem {
    /// Number of reduced dofs.
    pub n: usize,
    /// Column pointers (`n + 1`).
    pub col_ptr: Vec<u32>,
    /// Row indices.
    pub row_idx: Vec<u32>,
    /// Values (N/mm).
    pub values: Vec<f64>,
    /// Right-hand side (N).
    pub rhs: Vec<f64>,
    /// Stored triangle(s).
    pub storage: Storage,
}

impl ReducedSystem {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// `y = K_r x` (parallel over columns, deterministic).
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        match self.storage {
            Storage::Full => {
                y.par_iter_mut().enumerate().with_min_len(1024).for_each(|(j, yj)| {
                    let (a, b) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
                    let mut s = 0.0;
                    for k in a..b {
                        s += self.values[k] * x[self.row_idx[k] as usize];
                    }
                    *yj = s;
                });
            }
            Storage::Upper => {
                y.fill(0.0);
                for j in 0..self.n {
                    let (a, b) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
                    let mut s = 0.0;
                    for k in a..b {
                        let i = self.row_idx[k] as usize;
                        let v = self.values[k];
                        s += v * x[i];
                        if i != j {
                            y[i] += v * x[j];
                        }
                    }
                    y[j] += s;
                }
            }
        }
    }

    /// The diagonal entries.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n)
            .map(|j| {
                let (a, b) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
                match self.row_idx[a..b].binary_search(&(j as u32)) {
                    Ok(k) => self.values[a + k],
                    Err(_) => 0.0,
                }
            })
            .collect()
    }
}

/// Lamé parameters of each element's body.
fn body_lame(model: &Model) -> Vec<(f64, f64)> {
    model.bodies.iter().map(|b| b.material.lame()).collect()
}

/// Element stiffness into `k` (`(3·npe)²`, row-major); returns the volume or an inverted-element
/// error.
pub(crate) fn element_stiffness(
    model: &Model,
    lame: &[(f64, f64)],
    e: usize,
    k: &mut [f64],
) -> Result<f64, FeaError> {
    let mesh = &model.mesh;
    let c = mesh.element(e);
    let (lambda, mu) = lame[mesh.body()[e] as usize];
    let p = mesh.nodes();
    let vol = match mesh.order() {
        TetOrder::Linear => {
            let x: [Point3; 4] = std::array::from_fn(|i| p[c[i] as usize]);
            let kk: &mut [f64; 144] =
                k.try_into().map_err(|_| FeaError::SolverFailed { what: "element buffer".into() })?;
            tet4_stiffness(&x, lambda, mu, kk)
        }
        TetOrder::Quadratic => {
            let x: [Point3; 10] = std::array::from_fn(|i| p[c[i] as usize]);
            let kk: &mut [f64; 900] =
                k.try_into().map_err(|_| FeaError::SolverFailed { what: "element buffer".into() })?;
            tet10_stiffness(&x, lambda, mu, kk)
        }
    };
    if vol.is_nan() || vol <= 0.0 {
        return Err(FeaError::InvertedElement { element: e, volume_mm3: vol });
    }
    Ok(vol)
}

/// Elements per chunk of the value pass: large enough to feed the threads, small enough that the
/// chunk's element matrices (`4096 × 900 × 8 B` = 29 MB for Tet10) stay modest.
const CHUNK: usize = 4096;

/// Assembles the reduced system of `model` under `map`.
pub fn assemble(model: &Model, map: &DofMap, storage: Storage) -> Result<ReducedSystem, FeaError> {
    assemble_with_pattern(model, map, storage, &[])
}

/// Checks that each penalty has a positive stiffness, a finite gap and in-range, finite terms.
fn check_penalties(penalties: &[Penalty], nd: usize, what: &str) -> Result<(), FeaError> {
    for (i, p) in penalties.iter().enumerate() {
        if !(p.stiffness_n_per_mm.is_finite() && p.stiffness_n_per_mm > 0.0 && p.gap_mm.is_finite()) {
            return Err(FeaError::InvalidModel {
                what: format!("{what} {i}: stiffness must be positive and gap finite"),
            });
        }
        if let Some(&(d, _)) = p.terms.iter().find(|t| t.0 as usize >= nd || !t.1.is_finite()) {
            return Err(FeaError::InvalidModel {
                what: format!("{what} {i}: dof {d} out of range ({nd} dofs) or coefficient not finite"),
            });
        }
    }
    Ok(())
}

/// Like [`assemble`], but the sparsity pattern also holds the entries that the penalties
/// `pattern_only` would touch, with no values: [`add_penalties`] can then add any subset of them
/// later without changing the pattern (the contact active set reuses one ordering and one
/// symbolic factorization that way).
pub(crate) fn assemble_with_pattern(
    model: &Model,
    map: &DofMap,
    storage: Storage,
    pattern_only: &[Penalty],
) -> Result<ReducedSystem, FeaError> {
    let mesh = &model.mesh;
    let n = map.num_reduced();
    let ne = mesh.num_elements();
    let npe = mesh.order().nodes_per_element();
    let nde = 3 * npe;
    let nd = map.num_global();
    for (i, f) in model.forces.iter().enumerate() {
        if f.node as usize >= mesh.num_nodes() || !f.force_n.iter().all(|v| v.is_finite()) {
            return Err(FeaError::InvalidModel {
                what: format!("nodal force {i}: node {} out of range or force not finite", f.node),
            });
        }
    }
    check_penalties(&model.penalties, nd, "penalty")?;
    check_penalties(pattern_only, nd, "contact candidate")?;

    // Reduced dofs touched by each item (elements, then penalties), sorted and unique.
    let np = model.penalties.len();
    let items = ne + np + pattern_only.len();
    let item_lists: Vec<Vec<u32>> = (0..items)
        .into_par_iter()
        .with_min_len(256)
        .map(|it| {
            let mut v: Vec<u32> = Vec::with_capacity(nde);
            if it < ne {
                for &node in mesh.element(it) {
                    for a in 0..3 {
                        v.extend_from_slice(map.terms(3 * node as usize + a).0);
                    }
                }
            } else {
                let p = if it < ne + np { &model.penalties[it - ne] } else { &pattern_only[it - ne - np] };
                for &(d, _) in &p.terms {
                    v.extend_from_slice(map.terms(d as usize).0);
                }
            }
            v.sort_unstable();
            v.dedup();
            v
        })
        .collect();
    // Transpose: reduced dof → items.
    let mut cnt = vec![0u32; n + 1];
    for l in &item_lists {
        for &r in l {
            cnt[r as usize + 1] += 1;
        }
    }
    for i in 0..n {
        cnt[i + 1] += cnt[i];
    }
    let mut fill = cnt.clone();
    let mut dof_items = vec![0u32; cnt[n] as usize];
    for (it, l) in item_lists.iter().enumerate() {
        for &r in l {
            dof_items[fill[r as usize] as usize] = it as u32;
            fill[r as usize] += 1;
        }
    }
    drop(fill);
    // Column patterns.
    let cols: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .with_min_len(512)
        .map(|j| {
            let mut v: Vec<u32> = Vec::new();
            for &it in &dof_items[cnt[j] as usize..cnt[j + 1] as usize] {
                let l = &item_lists[it as usize];
                match storage {
                    Storage::Upper => v.extend(l.iter().copied().take_while(|&i| i as usize <= j)),
                    Storage::Full => v.extend_from_slice(l),
                }
            }
            v.sort_unstable();
            v.dedup();
            v
        })
        .collect();
    drop(dof_items);
    drop(cnt);
    drop(item_lists);
    let total: usize = cols.iter().map(|c| c.len()).sum();
    if total > u32::MAX as usize {
        return Err(FeaError::SolverFailed {
            what: format!("{total} stiffness entries exceed the 32-bit index range"),
        });
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(total);
    col_ptr.push(0u32);
    for c in cols {
        row_idx.extend_from_slice(&c);
        col_ptr.push(row_idx.len() as u32);
    }
    let mut values = vec![0.0f64; total];
    let mut rhs = vec![0.0f64; n];

    // Nodal forces: f_r += Tᵀ f.
    for f in &model.forces {
        for a in 0..3 {
            let (idx, coef, _) = map.terms(3 * f.node as usize + a);
            for (&r, &c) in idx.iter().zip(coef) {
                rhs[r as usize] += c * f.force_n[a];
            }
        }
    }

    // Column blocks for the parallel scatter: disjoint ranges of columns (and the rhs rows with the
    // same indices). The block count does not change any sum's order.
    let nblocks = (4 * rayon::current_num_threads()).clamp(1, n.max(1));
    let bounds: Vec<usize> = (0..=nblocks).map(|b| b * n / nblocks).collect();
    let lame = body_lame(model);
    let mut kbuf = vec![0.0f64; CHUNK.min(ne.max(1)) * nde * nde];
    let mut start = 0;
    while start < ne {
        let end = (start + CHUNK).min(ne);
        // Element matrices in parallel.
        kbuf[..(end - start) * nde * nde]
            .par_chunks_mut(nde * nde)
            .enumerate()
            .try_for_each(|(i, k)| element_stiffness(model, &lame, start + i, k).map(|_| ()))?;
        // Scatter in parallel over column blocks.
        let kref = &kbuf;
        let col_ptr_r = &col_ptr;
        let row_idx_r = &row_idx;
        let mut vslices = split_by_bounds(&mut values, &bounds, &col_ptr);
        let mut rslices = split_rows(&mut rhs, &bounds);
        vslices.par_iter_mut().zip(rslices.par_iter_mut()).enumerate().for_each(|(b, (vals, rh))| {
            let (c0, c1) = (bounds[b], bounds[b + 1]);
            let voff = col_ptr_r[c0] as usize;
            let mut dofs: Vec<usize> = Vec::with_capacity(nde);
            for e in start..end {
                let ke = &kref[(e - start) * nde * nde..(e - start + 1) * nde * nde];
                dofs.clear();
                for &node in mesh.element(e) {
                    for a in 0..3 {
                        dofs.push(3 * node as usize + a);
                    }
                }
                for (jl, &dj) in dofs.iter().enumerate() {
                    let (jidx, jcoef, _) = map.terms(dj);
                    for (&rj, &cj) in jidx.iter().zip(jcoef) {
                        let rj = rj as usize;
                        if rj < c0 || rj >= c1 {
                            continue;
                        }
                        let (a, bnd) = (col_ptr_r[rj] as usize, col_ptr_r[rj + 1] as usize);
                        let col = &row_idx_r[a..bnd];
                        for (il, &di) in dofs.iter().enumerate() {
                            let kij = ke[il * nde + jl];
                            if kij == 0.0 {
                                continue;
                            }
                            let (iidx, icoef, _) = map.terms(di);
                            for (&ri, &ci) in iidx.iter().zip(icoef) {
                                if storage == Storage::Upper && ri as usize > rj {
                                    continue;
                                }
                                if let Ok(pos) = col.binary_search(&ri) {
                                    vals[a + pos - voff] += ci * cj * kij;
                                }
                            }
                        }
                    }
                }
                // f_r −= Tᵀ K u₀ for the rows of this block.
                for (jl, &dj) in dofs.iter().enumerate() {
                    let u0j = map.terms(dj).2;
                    if u0j == 0.0 {
                        continue;
                    }
                    for (il, &di) in dofs.iter().enumerate() {
                        let kij = ke[il * nde + jl];
                        let (iidx, icoef, _) = map.terms(di);
                        for (&ri, &ci) in iidx.iter().zip(icoef) {
                            let ri = ri as usize;
                            if ri >= c0 && ri < c1 {
                                rh[ri - c0] -= ci * kij * u0j;
                            }
                        }
                    }
                }
            }
        });
        start = end;
    }

    let mut sys = ReducedSystem { n, col_ptr, row_idx, values, rhs, storage };
    add_penalties(&mut sys, map, &model.penalties);
    Ok(sys)
}

/// Adds the penalties `k·c_r c_rᵀ` to the matrix and `k·(g − c·u₀)·c_r` to the right-hand side
/// of `sys`, sequentially in penalty order. Entries outside the pattern of `sys` are skipped, so
/// the pattern must hold them (see [`assemble_with_pattern`]).
pub(crate) fn add_penalties(sys: &mut ReducedSystem, map: &DofMap, penalties: &[Penalty]) {
    let storage = sys.storage;
    for p in penalties {
        let cr = reduced_terms(map, p);
        let g = p.gap_mm - p.terms.iter().map(|&(d, c)| c * map.terms(d as usize).2).sum::<f64>();
        let k = p.stiffness_n_per_mm;
        for &(rj, cj) in &cr {
            sys.rhs[rj as usize] += k * g * cj;
            let (a, b) = (sys.col_ptr[rj as usize] as usize, sys.col_ptr[rj as usize + 1] as usize);
            for &(ri, ci) in &cr {
                if storage == Storage::Upper && ri > rj {
                    continue;
                }
                if let Ok(pos) = sys.row_idx[a..b].binary_search(&ri) {
                    sys.values[a + pos] += k * ci * cj;
                }
            }
        }
    }
}

/// The reduced-dof vector `c_r` of a penalty (`c·u` through the constraint map: `Σ c·u = c_r·u_r +
/// const`), sorted by reduced dof, repeated dofs merged.
pub(crate) fn reduced_terms(map: &DofMap, p: &Penalty) -> Vec<(u32, f64)> {
    let mut cr: Vec<(u32, f64)> = Vec::new();
    for &(d, c) in &p.terms {
        let (idx, coef, _) = map.terms(d as usize);
        cr.extend(idx.iter().zip(coef).map(|(&r, &k)| (r, c * k)));
    }
    cr.sort_unstable_by_key(|t| t.0);
    let mut out: Vec<(u32, f64)> = Vec::with_capacity(cr.len());
    for (r, c) in cr {
        match out.last_mut() {
            Some(l) if l.0 == r => l.1 += c,
            _ => out.push((r, c)),
        }
    }
    out
}

/// Splits `values` into the slices of the column ranges `bounds`.
fn split_by_bounds<'a>(values: &'a mut [f64], bounds: &[usize], col_ptr: &[u32]) -> Vec<&'a mut [f64]> {
    let mut out = Vec::with_capacity(bounds.len() - 1);
    let mut rest = values;
    for w in bounds.windows(2) {
        let len = (col_ptr[w[1]] - col_ptr[w[0]]) as usize;
        let (a, b) = rest.split_at_mut(len);
        out.push(a);
        rest = b;
    }
    out
}

/// Splits `rhs` into the row ranges `bounds`.
fn split_rows<'a>(rhs: &'a mut [f64], bounds: &[usize]) -> Vec<&'a mut [f64]> {
    let mut out = Vec::with_capacity(bounds.len() - 1);
    let mut rest = rhs;
    for w in bounds.windows(2) {
        let (a, b) = rest.split_at_mut(w[1] - w[0]);
        out.push(a);
        rest = b;
    }
    out
}

/// Reaction forces (N) at every fixed dof, `R = (K u)_d − f_d`, with `u` the global displacement
/// (mm, `3·node + axis`); penalty terms on fixed dofs are included. Returned in `Model::fixed`
/// order (a dof listed twice gets the same reaction twice).
pub fn reactions(model: &Model, u: &[f64]) -> Result<Vec<f64>, FeaError> {
    let mesh = &model.mesh;
    let nd = 3 * mesh.num_nodes();
    let mut is_fixed = vec![false; nd];
    for f in &model.fixed {
        is_fixed[3 * f.node as usize + f.axis as usize] = true;
    }
    let npe = mesh.order().nodes_per_element();
    let nde = 3 * npe;
    let lame = body_lame(model);
    let elems: Vec<usize> = (0..mesh.num_elements())
        .filter(|&e| mesh.element(e).iter().any(|&n| (0..3).any(|a| is_fixed[3 * n as usize + a])))
        .collect();
    let parts: Vec<Vec<(usize, f64)>> = elems
        .par_iter()
        .map(|&e| -> Result<Vec<(usize, f64)>, FeaError> {
            let mut k = vec![0.0; nde * nde];
            element_stiffness(model, &lame, e, &mut k)?;
            let dofs: Vec<usize> =
                mesh.element(e).iter().flat_map(|&n| (0..3).map(move |a| 3 * n as usize + a)).collect();
            Ok(dofs
                .iter()
                .enumerate()
                .filter(|(_, &d)| is_fixed[d])
                .map(|(i, &d)| (d, (0..nde).map(|j| k[i * nde + j] * u[dofs[j]]).sum::<f64>()))
                .collect())
        })
        .collect::<Result<_, _>>()?;
    let mut r = vec![0.0; nd];
    for p in parts {
        for (d, v) in p {
            r[d] += v;
        }
    }
    for p in &model.penalties {
        let s: f64 = p.terms.iter().map(|&(d, c)| c * u[d as usize]).sum::<f64>() - p.gap_mm;
        for &(d, c) in &p.terms {
            if is_fixed[d as usize] {
                r[d as usize] += p.stiffness_n_per_mm * s * c;
            }
        }
    }
    for f in &model.forces {
        for a in 0..3 {
            let d = 3 * f.node as usize + a;
            if is_fixed[d] {
                r[d] -= f.force_n[a];
            }
        }
    }
    Ok(model.fixed.iter().map(|f| r[3 * f.node as usize + f.axis as usize]).collect())
}
