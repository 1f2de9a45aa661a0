//! Solvers of the reduced system `S δr = b`, S held by the blocks of its
//! upper pattern (`structure.rs`): faer's dense Cholesky (small systems),
//! faer's supernodal sparse Cholesky with the ordering analysed once (large
//! systems), and conjugate gradients preconditioned by the inverted
//! diagonal blocks of S (Schur–Jacobi, Ceres' inexact steps) for bundle
//! problems whose factor would not fit. Each also gives what the statistics
//! need: the pivot test for rank defects and `S⁻¹` on the pattern of S.

use crate::sparse::SparseLlt;
use crate::structure::Structure;
use crate::LsqError;
use faer::linalg::solvers::Solve;
use faer::sparse::Pair;
use faer::{Mat, Side};

/// Which reduced solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ReducedKind {
    Dense,
    Sparse,
    Iterative,
}

/// Why a reduced system has no solution: not positive definite at the
/// pivot of this reduced scalar unknown (if known).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite(pub Option<usize>);

/// Visits the lower-triangle scalar entries of S in a fixed order:
/// `f(row, col, value)`.
pub(crate) fn lower_entries(st: &Structure, s: &[f64], mut f: impl FnMut(usize, usize, f64)) {
    for a in 0..st.reduced.len() {
        let (oa, ta) = (st.reduced_offset[a], st.t_red(a));
        for slot in st.row_start[a]..st.row_start[a + 1] {
            let b = st.block_col[slot] as usize;
            let (ob, tb) = (st.reduced_offset[b], st.t_red(b));
            let v = &s[st.slot_offset[slot]..st.slot_offset[slot + 1]];
            for i in 0..ta {
                for j in 0..tb {
                    if a == b {
                        if i >= j {
                            f(oa + i, oa + j, v[i * tb + j]);
                        }
                    } else {
                        // (oa + i, ob + j) is above the diagonal: its mirror.
                        f(ob + j, oa + i, v[i * tb + j]);
                    }
                }
            }
        }
    }
}

/// The diagonal of S (reduced scalar order).
pub(crate) fn diagonal(st: &Structure, s: &[f64]) -> Vec<f64> {
    let mut d = vec![0.0; st.nr()];
    for a in 0..st.reduced.len() {
        let (o, t) = (st.reduced_offset[a], st.t_red(a));
        let v = &s[st.slot_offset[st.row_start[a]]..];
        for i in 0..t {
            d[o + i] = v[i * t + i];
        }
    }
    d
}

/// The dense symmetric S (both triangles).
pub(crate) fn dense(st: &Structure, s: &[f64]) -> Mat<f64> {
    let n = st.nr();
    let mut m = Mat::<f64>::zeros(n, n);
    lower_entries(st, s, |r, c, v| {
        m[(r, c)] = v;
        m[(c, r)] = v;
    });
    m
}

/// State kept across iterations.
pub(crate) struct ReducedSolver {
    pub kind: ReducedKind,
    sparse: Option<SparseLlt>,
    dense: Option<faer::linalg::solvers::Llt<f64>>,
    /// Relative residual at which CG stops (Ceres' η).
    pub eta: f64,
    /// CG iteration cap.
    pub max_cg: usize,
    /// CG iterations of the last solve.
    pub last_cg: usize,
}

impl ReducedSolver {
    pub fn new(kind: ReducedKind, st: &Structure) -> Result<Self, LsqError> {
        let sparse = if kind == ReducedKind::Sparse {
            Some(Self::analyse(st)?)
        } else {
            None
        };
        Ok(ReducedSolver {
            kind,
            sparse,
            dense: None,
            eta: 0.1,
            max_cg: 500,
            last_cg: 0,
        })
    }

    /// The cheaper of the dense and the sparse factorisation of S: dense
    /// for small systems and for nearly dense ones, sparse when it costs
    /// under a quarter of the dense operations or S is beyond the dense limit.
    pub fn cheaper(st: &Structure) -> Result<Self, LsqError> {
        let n = st.nr();
        if n <= 200 {
            return Self::new(ReducedKind::Dense, st);
        }
        let sparse = Self::analyse(st)?;
        let dense_flops = (n as f64).powi(3) / 3.0;
        let kind = if n > crate::DENSE_LIMIT || sparse.flops() < 0.25 * dense_flops {
            ReducedKind::Sparse
        } else {
            ReducedKind::Dense
        };
        Ok(ReducedSolver {
            kind,
            sparse: (kind == ReducedKind::Sparse).then_some(sparse),
            dense: None,
            eta: 0.1,
            max_cg: 500,
            last_cg: 0,
        })
    }

    fn analyse(st: &Structure) -> Result<SparseLlt, LsqError> {
        let zeros = vec![0.0; st.slot_offset[st.block_col.len()]];
        let mut idx = Vec::new();
        lower_entries(st, &zeros, |r, c, _| idx.push(Pair::new(r, c)));
        SparseLlt::analyse(st.nr(), &idx)
    }

    /// Factors S (dense or sparse; the iterative solver factors nothing).
    pub fn factor(&mut self, st: &Structure, s: &[f64]) -> Result<(), NotPositiveDefinite> {
        match self.kind {
            ReducedKind::Dense | ReducedKind::Iterative => {
                let m = dense(st, s);
                match m.as_ref().llt(Side::Lower) {
                    Ok(llt) => {
                        self.dense = Some(llt);
                        Ok(())
                    }
                    Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                        self.dense = None;
                        Err(NotPositiveDefinite(Some(index)))
                    }
                }
            }
            ReducedKind::Sparse => {
                let sp = self.sparse.as_mut().ok_or(NotPositiveDefinite(None))?;
                let mut vals = Vec::with_capacity(s.len());
                lower_entries(st, s, |_, _, v| vals.push(v));
                sp.factor(&vals).map_err(NotPositiveDefinite)
            }
        }
    }

    /// Solves with the last factorisation, in place.
    pub fn solve_factored(&self, rhs: &mut [f64]) {
        match (&self.dense, &self.sparse, self.kind) {
            (_, Some(sp), ReducedKind::Sparse) => sp.solve_in_place(rhs),
            (Some(llt), _, _) => {
                let mut b = Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
                llt.solve_in_place(b.as_mut());
                for (i, r) in rhs.iter_mut().enumerate() {
                    *r = b[(i, 0)];
                }
            }
            _ => rhs.fill(f64::NAN),
        }
    }

    /// One step: `S x = b` by the solver's method; `Err` when S is not
    /// positive definite (the damping then grows).
    pub fn solve(&mut self, st: &Structure, s: &[f64], b: &[f64]) -> Result<Vec<f64>, NotPositiveDefinite> {
        let x = match self.kind {
            ReducedKind::Iterative => {
                let (x, its) = pcg(st, s, b, self.eta, self.max_cg)?;
                self.last_cg = its;
                x
            }
            _ => {
                self.factor(st, s)?;
                let mut x = b.to_vec();
                self.solve_factored(&mut x);
                x
            }
        };
        if x.iter().all(|v| v.is_finite()) {
            Ok(x)
        } else {
            Err(NotPositiveDefinite(None))
        }
    }

    /// The engine's pivot test on the last factorisation: a pivot below
    /// `tol` of its diagonal entry (the reduced scalar unknown), if any.
    pub fn weak_pivot(&self, st: &Structure, s: &[f64], tol: f64) -> Option<usize> {
        let d = diagonal(st, s);
        match (&self.dense, &self.sparse, self.kind) {
            (_, Some(sp), ReducedKind::Sparse) => sp.weak_pivot(&d, tol),
            (Some(llt), _, _) => {
                let l = llt.L();
                (0..d.len()).find(|&i| l[(i, i)] * l[(i, i)] < tol * d[i])
            }
            _ => None,
        }
    }

    /// `S⁻¹` on the slots of S (same layout), from the last factorisation:
    /// the full inverse for the dense solver (also returned), the selected
    /// inverse for the sparse one.
    pub fn inverse_on_pattern(&self, st: &Structure) -> Result<(Vec<f64>, Option<Mat<f64>>), LsqError> {
        match (&self.dense, &self.sparse, self.kind) {
            (_, Some(sp), ReducedKind::Sparse) => {
                let selected = sp.selected_inverse().ok_or(LsqError::LinearAlgebra {
                    what: "the sparse factor is not supernodal".into(),
                })?;
                let mut reader = selected.reader();
                Ok((on_slots(st, |i, j| reader.get(i, j))?, None))
            }
            (Some(llt), _, _) => {
                let n = st.nr();
                let mut inv = Mat::<f64>::identity(n, n);
                llt.solve_in_place(inv.as_mut());
                let q = on_slots(st, |i, j| Some(inv[(i, j)]))?;
                Ok((q, Some(inv)))
            }
            _ => Err(LsqError::LinearAlgebra {
                what: "no factorisation to invert".into(),
            }),
        }
    }
}

/// The entries `get(i, j)` of a matrix on the slots of S.
fn on_slots(st: &Structure, mut get: impl FnMut(usize, usize) -> Option<f64>) -> Result<Vec<f64>, LsqError> {
    let mut q = vec![0.0; st.slot_offset[st.block_col.len()]];
    for a in 0..st.reduced.len() {
        let (oa, ta) = (st.reduced_offset[a], st.t_red(a));
        for slot in st.row_start[a]..st.row_start[a + 1] {
            let b = st.block_col[slot] as usize;
            let (ob, tb) = (st.reduced_offset[b], st.t_red(b));
            let out = &mut q[st.slot_offset[slot]..st.slot_offset[slot + 1]];
            for i in 0..ta {
                for j in 0..tb {
                    out[i * tb + j] = get(oa + i, ob + j).ok_or(LsqError::LinearAlgebra {
                        what: "the selected inverse misses an entry of S's pattern".into(),
                    })?;
                }
            }
        }
    }
    Ok(q)
}

/// `y = S x` from the upper blocks.
fn mul(st: &Structure, s: &[f64], x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for a in 0..st.reduced.len() {
        let (oa, ta) = (st.reduced_offset[a], st.t_red(a));
        for slot in st.row_start[a]..st.row_start[a + 1] {
            let b = st.block_col[slot] as usize;
            let (ob, tb) = (st.reduced_offset[b], st.t_red(b));
            let v = &s[st.slot_offset[slot]..st.slot_offset[slot + 1]];
            for i in 0..ta {
                let mut acc = 0.0;
                for j in 0..tb {
                    acc += v[i * tb + j] * x[ob + j];
                }
                y[oa + i] += acc;
            }
            if a != b {
                for j in 0..tb {
                    let mut acc = 0.0;
                    for i in 0..ta {
                        acc += v[i * tb + j] * x[oa + i];
                    }
                    y[ob + j] += acc;
                }
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Conjugate gradients on S preconditioned by its inverted diagonal blocks
/// (Schur–Jacobi), from x = 0, until `|r| ≤ η |b|`.
fn pcg(
    st: &Structure,
    s: &[f64],
    b: &[f64],
    eta: f64,
    max_iterations: usize,
) -> Result<(Vec<f64>, usize), NotPositiveDefinite> {
    let nred = st.reduced.len();
    let mut pre: Vec<Vec<f64>> = Vec::with_capacity(nred);
    for a in 0..nred {
        let t = st.t_red(a);
        let d = &s[st.slot_offset[st.row_start[a]]..st.slot_offset[st.row_start[a]] + t * t];
        let mut inv = vec![0.0; t * t];
        if !crate::schur::small_cholesky_inverse(d, t, 0.0, &mut inv) {
            return Err(NotPositiveDefinite(Some(st.reduced_offset[a])));
        }
        pre.push(inv);
    }
    let apply = |r: &[f64], z: &mut [f64]| {
        for (a, m) in pre.iter().enumerate() {
            let (o, t) = (st.reduced_offset[a], st.t_red(a));
            for i in 0..t {
                z[o + i] = (0..t).map(|j| m[i * t + j] * r[o + j]).sum();
            }
        }
    };
    let n = st.nr();
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut z = vec![0.0; n];
    apply(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let bnorm = dot(b, b).sqrt();
    let mut rz = dot(&r, &z);
    if bnorm == 0.0 {
        return Ok((x, 0));
    }
    for it in 1..=max_iterations {
        mul(st, s, &p, &mut q);
        let pq = dot(&p, &q);
        if pq <= 0.0 || !pq.is_finite() {
            return Err(NotPositiveDefinite(None));
        }
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += p[i] * alpha;
            r[i] -= q[i] * alpha;
        }
        if dot(&r, &r).sqrt() <= eta * bnorm {
            return Ok((x, it));
        }
        apply(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + p[i] * beta;
        }
    }
    Ok((x, max_iterations))
}
