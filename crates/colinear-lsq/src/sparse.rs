//! faer's supernodal sparse Cholesky of the reduced system, with the
//! symbolic analysis (AMD ordering, elimination tree, supernodes) done once
//! per problem, and the selected inverse of the factor.
//!
//! # Selected inversion (Takahashi et al. 1973)
//!
//! With `S = L Lᵀ` (permuted), `Z = S⁻¹` satisfies `Z = L⁻ᵀ L⁻¹`, and its
//! entries on the pattern of `L` follow from `L` alone, supernode by
//! supernode from the last: for a supernode with columns J, diagonal block
//! `L_JJ` and rows P below it (`L_PJ`), with `U = L_PJ L_JJ⁻¹`,
//!
//! ```text
//! Z_PJ = −Z_PP U,      Z_JJ = (L_JJ L_JJᵀ)⁻¹ − Uᵀ Z_PJ
//! ```
//!
//! `Z_PP` lies in later supernodes and on their pattern (the rows P of a
//! supernode form a clique of the filled graph), so it is known when it is
//! needed. This gives every entry of `S⁻¹` on the pattern of S — the
//! covariances of every photo and camera and of every pair that shares a
//! point — at about the cost of the factorisation, without the dense
//! inverse.

use crate::LsqError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError as DenseLltError, LltRegularization};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::sparse::linalg::cholesky::supernodal::{SupernodalLltRef, SymbolicSupernodalCholesky};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{Accum, Mat, MatMut, Par, Side};

fn algebra(what: impl std::fmt::Debug) -> LsqError {
    LsqError::LinearAlgebra {
        what: format!("{what:?}"),
    }
}

/// The parallelism of faer's kernels: rayon's threads from four on. Two
/// threads are often the two hyperthreads of one core (as on the machines
/// the benchmarks ran on), where faer's parallel supernodal factorisation
/// measured 20–40 % slower than its sequential one, at 1,000 and at 10,000
/// photos alike.
pub(crate) fn par() -> Par {
    let n = rayon::current_num_threads();
    if n < 4 {
        Par::Seq
    } else {
        Par::rayon(n)
    }
}

/// The operations of a supernodal factorisation (dense kernels per supernode).
fn flops(symbolic: &SymbolicCholesky<usize>) -> f64 {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Supernodal(sn) => (0..sn.n_supernodes())
            .map(|s| {
                let node = sn.supernode(s);
                let c = (sn.supernode_end()[s] - sn.supernode_begin()[s]) as f64;
                let p = node.pattern().len() as f64;
                c * c * c / 3.0 + c * c * p + c * p * p
            })
            .sum(),
        SymbolicCholeskyRaw::Simplicial(_) => f64::INFINITY,
    }
}

/// A sparse Cholesky factorisation of a fixed pattern.
pub(crate) struct SparseLlt {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    symbolic: SymbolicCholesky<usize>,
    l: Vec<f64>,
}

impl SparseLlt {
    /// Analyses the lower-triangle pattern `idx` of an n × n matrix (the
    /// order of `idx` is the order values come in later) under AMD.
    pub fn analyse(n: usize, idx: &[Pair<usize, usize>]) -> Result<Self, LsqError> {
        let (pattern, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, idx).map_err(algebra)?;
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(pattern.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)
            .map_err(algebra)?;
        let l = vec![0.0; symbolic.len_val()];
        Ok(SparseLlt {
            n,
            pattern,
            argsort,
            symbolic,
            l,
        })
    }

    /// The operations of a numeric factorisation.
    pub fn flops(&self) -> f64 {
        flops(&self.symbolic)
    }

    /// The permuted position of original index i, and back.
    fn perm(&self) -> (Vec<usize>, Vec<usize>) {
        match self.symbolic.perm() {
            Some(p) => {
                let (fwd, inv) = p.arrays();
                (fwd.to_vec(), inv.to_vec())
            }
            None => ((0..self.n).collect(), (0..self.n).collect()),
        }
    }

    /// Factors the matrix whose lower-triangle values `vals` come in the
    /// order of the analysed indices. `Err(Some(i))`: not positive definite,
    /// the pivot of original index i failed.
    pub fn factor(&mut self, vals: &[f64]) -> Result<(), Option<usize>> {
        let mat = SparseColMat::new_from_argsort(self.pattern.clone(), &self.argsort, vals).map_err(|_| None)?;
        let par = par();
        let req = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(|_| None)?;
        let result = self.symbolic.factorize_numeric_llt(
            &mut self.l,
            mat.as_ref(),
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        match result {
            Ok(_) => Ok(()),
            Err(DenseLltError::NonPositivePivot { index }) => {
                // The supernodal factorisation reports the 0-based permuted column.
                let (fwd, _) = self.perm();
                Err(fwd.get(index).copied())
            }
        }
    }

    /// Solves `S x = rhs` in place with the last factorisation.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        let par = par();
        let req = self.symbolic.solve_in_place_scratch::<f64>(1, par);
        let Ok(mut mem) = MemBuffer::try_new(req) else {
            rhs.fill(f64::NAN);
            return;
        };
        let mut b = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        LltRef::new(&self.symbolic, &self.l).solve_in_place_with_conj(
            faer::Conj::No,
            b.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
    }

    fn supernodal(&self) -> Option<&SymbolicSupernodalCholesky<usize>> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => Some(s),
            SymbolicCholeskyRaw::Simplicial(_) => None,
        }
    }

    /// The pivot test of the engine (`rank.rs`): the first original index
    /// whose pivot `L_jj²` falls below `tol` of the matrix's diagonal entry
    /// `diag[j]` (original order).
    pub fn weak_pivot(&self, diag: &[f64], tol: f64) -> Option<usize> {
        let sn = self.supernodal()?;
        let (fwd, _) = self.perm();
        let f = SupernodalLltRef::<usize, f64>::new(sn, &self.l);
        for s in 0..sn.n_supernodes() {
            let node = f.supernode(s);
            let v = node.val();
            for k in 0..v.ncols() {
                let j = node.start() + k;
                let l = v[(k, k)];
                if l * l < tol * diag[fwd[j]] {
                    return Some(fwd[j]);
                }
            }
        }
        None
    }

    /// The entries of `S⁻¹` on the pattern of L (see the module
    /// documentation); `None` when the factor is not supernodal.
    pub fn selected_inverse(&self) -> Option<SelectedInverse> {
        let sn = self.supernodal()?;
        let f = SupernodalLltRef::<usize, f64>::new(sn, &self.l);
        let ns = sn.n_supernodes();
        let begin: Vec<usize> = (0..=ns)
            .map(|s| if s < ns { sn.supernode_begin()[s] } else { self.n })
            .collect();
        let mut col_super = vec![0usize; self.n];
        for s in 0..ns {
            for c in begin[s]..begin[s + 1] {
                col_super[c] = s;
            }
        }
        let val_start: Vec<usize> = sn.col_ptr_for_val().to_vec();
        let mut z = vec![0.0; self.l.len()];
        let par = par();
        let (mut local, mut seen, mut stamp) = (vec![0usize; self.n], vec![0u32; self.n], 0u32);
        for s in (0..ns).rev() {
            let node = f.supernode(s);
            let pat: Vec<usize> = node.pattern().to_vec();
            let lv = node.val();
            let (c, p) = (lv.ncols(), pat.len());
            // L_JJ⁻¹ (lower), U = L_PJ L_JJ⁻¹.
            let mut linv = Mat::<f64>::identity(c, c);
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(lv.subrows(0, c), linv.as_mut(), par);
            let mut u = Mat::<f64>::zeros(p, c);
            matmul(u.as_mut(), Accum::Replace, lv.subrows(c, p), linv.as_ref(), 1.0, par);
            // Z_PP gathered from the later supernodes: each one's rows are
            // scattered once into `local` (global row → its row there), so
            // that every entry is one lookup.
            let mut zpp = Mat::<f64>::zeros(p, p);
            let mut current = usize::MAX;
            for k in 0..p {
                let col = pat[k];
                let s2 = col_super[col];
                let (b0, b1) = (begin[s2], begin[s2 + 1]);
                let nrows2 = (val_start[s2 + 1] - val_start[s2]) / (b1 - b0);
                if s2 != current {
                    current = s2;
                    stamp += 1;
                    for (q, &row) in f.supernode(s2).pattern().iter().enumerate() {
                        local[row] = (b1 - b0) + q;
                        seen[row] = stamp;
                    }
                }
                let kk = col - b0;
                let column = &z[val_start[s2] + kk * nrows2..val_start[s2] + (kk + 1) * nrows2];
                for i in k..p {
                    let row = pat[i];
                    let r2 = if row < b1 {
                        row - b0
                    } else if seen[row] == stamp {
                        local[row]
                    } else {
                        return None;
                    };
                    // The lower triangle only: one contiguous column.
                    zpp[(i, k)] = column[r2];
                }
            }
            // Z_PJ = −Z_PP U with Z_PP symmetric, from its lower triangle:
            // −(tril(Z_PP) U + strict_tril(Z_PP)ᵀ U).
            let mut zpj = Mat::<f64>::zeros(p, c);
            let (full, lower) = (BlockStructure::Rectangular, BlockStructure::TriangularLower);
            triangular::matmul(
                zpj.as_mut(),
                full,
                Accum::Replace,
                zpp.as_ref(),
                lower,
                u.as_ref(),
                full,
                -1.0,
                par,
            );
            triangular::matmul(
                zpj.as_mut(),
                full,
                Accum::Add,
                zpp.transpose(),
                BlockStructure::StrictTriangularUpper,
                u.as_ref(),
                full,
                -1.0,
                par,
            );
            // Z_JJ = L_JJ⁻ᵀ L_JJ⁻¹ − Uᵀ Z_PJ.
            let mut zjj = Mat::<f64>::zeros(c, c);
            matmul(zjj.as_mut(), Accum::Replace, linv.transpose(), linv.as_ref(), 1.0, par);
            matmul(zjj.as_mut(), Accum::Add, u.transpose(), zpj.as_ref(), -1.0, par);
            let nrows = c + p;
            let base = val_start[s];
            for j in 0..c {
                for i in 0..c {
                    z[base + j * nrows + i] = zjj[(i, j)];
                }
                for i in 0..p {
                    z[base + j * nrows + c + i] = zpj[(i, j)];
                }
            }
        }
        let (_, inv) = self.perm();
        let patterns: Vec<Vec<usize>> = (0..ns).map(|s| f.supernode(s).pattern().to_vec()).collect();
        Some(SelectedInverse {
            z,
            begin,
            col_super,
            val_start,
            patterns,
            inv,
        })
    }
}

/// Entries of `S⁻¹` on the pattern of its Cholesky factor.
pub(crate) struct SelectedInverse {
    z: Vec<f64>,
    begin: Vec<usize>,
    col_super: Vec<usize>,
    val_start: Vec<usize>,
    patterns: Vec<Vec<usize>>,
    /// Original index → permuted.
    inv: Vec<usize>,
}

impl SelectedInverse {
    /// A reader of entries that scatters the rows of the supernode last
    /// read once, so that reading many entries of the same supernodes —
    /// a block's columns stay together in the ordering — is one lookup
    /// each, not a search of the pattern.
    pub fn reader(&self) -> SelectedReader<'_> {
        let n = self.inv.len();
        SelectedReader {
            inv: self,
            local: vec![0; n],
            seen: vec![u32::MAX; n],
            current: u32::MAX,
        }
    }
}

/// See [`SelectedInverse::reader`].
pub(crate) struct SelectedReader<'a> {
    inv: &'a SelectedInverse,
    /// Permuted row → its position in the current supernode's rows.
    local: Vec<u32>,
    /// Permuted row → the supernode whose rows `local` holds for it.
    seen: Vec<u32>,
    current: u32,
}

impl SelectedReader<'_> {
    /// `(S⁻¹)_ij` (original indices), if it lies on the factor's pattern.
    pub fn get(&mut self, i: usize, j: usize) -> Option<f64> {
        let si = self.inv;
        let (a, b) = (si.inv[i], si.inv[j]);
        let (row, col) = if a >= b { (a, b) } else { (b, a) };
        let s = si.col_super[col];
        let (b0, b1) = (si.begin[s], si.begin[s + 1]);
        let c = b1 - b0;
        let nrows = (si.val_start[s + 1] - si.val_start[s]) / c;
        let r = if row < b1 {
            row - b0
        } else {
            if self.current != s as u32 {
                self.current = s as u32;
                for (q, &pr) in si.patterns[s].iter().enumerate() {
                    self.local[pr] = (c + q) as u32;
                    self.seen[pr] = s as u32;
                }
            }
            if self.seen[row] != s as u32 {
                return None;
            }
            self.local[row] as usize
        };
        Some(si.z[si.val_start[s] + (col - b0) * nrows + r])
    }
}
