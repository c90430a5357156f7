//! The one sparse SPD solve of the crate (the fit's normal equations and the harmonic maps):
//! faer's sparse Cholesky with AMD ordering, run sequentially (`Par::Seq`) so the result is the same
//! bytes whatever the thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymmetricOrdering};
use faer::sparse::SparseColMat;
use faer::{Mat, Par, Side};

/// Solves `A X = B` in place of `b` for `A` given by its lower triangle. The error says which
/// step failed (`what` names the system in it).
pub(crate) fn spd_solve(
    a: &SparseColMat<usize, f64>,
    mut b: Mat<f64>,
    what: &str,
) -> Result<Mat<f64>, String> {
    let symbolic =
        factorize_symbolic_cholesky(a.symbolic(), Side::Lower, SymmetricOrdering::Amd, Default::default())
            .map_err(|e| format!("symbolic factorisation of {what}: {e:?}"))?;
    let mut lval = vec![0.0f64; symbolic.len_val()];
    let par = Par::Seq;
    let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
    let mut mem = MemBuffer::try_new(req).map_err(|_| format!("out of memory factorising {what}"))?;
    symbolic
        .factorize_numeric_llt::<f64>(
            &mut lval,
            a.as_ref(),
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| format!("{what} is singular ({e:?})"))?;
    let req = symbolic.solve_in_place_scratch::<f64>(b.ncols(), par);
    let mut mem = MemBuffer::try_new(req).map_err(|_| format!("out of memory solving {what}"))?;
    LltRef::new(&symbolic, &lval).solve_in_place_with_conj(
        faer::Conj::No,
        b.as_mut(),
        par,
        MemStack::new(&mut mem),
    );
    Ok(b)
}
