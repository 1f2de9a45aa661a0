//! The structure of a problem, analysed once before iterating (as Ceres'
//! `DetectStructure` and its block-sparse layout): which blocks are reduced
//! (photos, cameras) and which eliminated (points), the residuals grouped
//! by the eliminated block they touch, where every residual's values and
//! tangent Jacobians live in flat stores, the block pattern of the reduced
//! matrix `S` with a slot for every pair of reduced blocks that share a
//! point or a residual, and for every group the slots of its pairs — so
//! that no iteration searches or allocates.

use crate::{BlockId, LsqError, Problem, ResidualId};

/// "None" in the index arrays.
pub(crate) const NONE: u32 = u32::MAX;

/// Parts the groups are cut into for threads (fixed: see `group_parts`).
pub(crate) const PARTS: usize = 32;

/// Largest tangent size of an eliminated block.
pub const MAX_ELIMINATED: usize = 3;

/// See the module documentation.
#[derive(Debug, Clone)]
pub(crate) struct Structure {
    /// Per block: tangent size.
    pub tangent: Vec<usize>,
    /// Per block: is `∂x/∂δ` the identity (nothing fixed, Euclidean)?
    pub identity: Vec<bool>,
    /// Per block: the ambient component each tangent component moves.
    pub tangent_to_ambient: Vec<Vec<usize>>,
    /// Per residual (by id): is every block with unknowns an identity
    /// manifold, so that its Jacobians are written straight into the store?
    pub direct: Vec<bool>,
    /// Per block: index among the reduced blocks, or [`NONE`].
    pub reduced_of: Vec<u32>,
    /// Per block: index among the eliminated blocks, or [`NONE`].
    pub elim_of: Vec<u32>,
    /// Reduced index → block.
    pub reduced: Vec<usize>,
    /// Reduced index → first scalar unknown; one more entry: `nr`.
    pub reduced_offset: Vec<usize>,
    /// Eliminated index → block.
    pub elim: Vec<usize>,
    /// Tangent size of every eliminated block (0 when there are none).
    pub e: usize,
    /// Residual ids, group by group (the residuals touching eliminated
    /// block g are `order[group_start[g]..group_start[g + 1]]`), then the
    /// free residuals (touching reduced blocks only) to the end.
    pub order: Vec<usize>,
    /// See `order`; `ne + 1` entries.
    pub group_start: Vec<usize>,
    /// Per position in `order`: start of the residual's values in the
    /// residual store (one more entry: its length). The stores follow
    /// `order`, so that every group's residuals are contiguous.
    pub res_offset: Vec<usize>,
    /// Per position in `order`: start of the residual's tangent Jacobians
    /// in the Jacobian store: one m × tangent row-major block per parameter
    /// block, in the residual's block order (blocks without unknowns take
    /// no room).
    pub jac_offset: Vec<usize>,
    /// Per residual id: its position in `order`.
    pub position: Vec<usize>,
    /// Per group: its reduced blocks are `gred[gred_start[g]..gred_start[g + 1]]`
    /// (reduced indices, ascending).
    pub gred_start: Vec<usize>,
    /// See `gred_start`.
    pub gred: Vec<u32>,
    /// Per entry of `gred`: start of its coupling `W` (t × e, row-major) in
    /// the W store; one more entry: the store's length.
    pub w_offset: Vec<usize>,
    /// Per group: its pair slots start at `pair_start[g]` (k(k+1)/2 of them).
    pub pair_start: Vec<usize>,
    /// The slot in S of each pair (a ≤ b) of a group's reduced blocks, row
    /// by row: pair (a, b) of k at `a·k − a(a−1)/2 + (b − a)`.
    pub pair_slot: Vec<u32>,
    /// Parallel to the problem's residual block lists: the block's position
    /// in its group's `gred` (residuals of a group), or in the free
    /// residual's own `free_red` list; [`NONE`] for eliminated blocks and
    /// blocks without unknowns.
    pub local: Vec<u32>,
    /// Per free residual (in `order`): its pair slots start here.
    pub free_pair_start: Vec<usize>,
    /// Pair slots of the free residuals, as `pair_slot`.
    pub free_pair_slot: Vec<u32>,
    /// Per free residual (in `order`): its reduced indices start here.
    pub free_red_start: Vec<usize>,
    /// Reduced indices of each free residual, ascending and distinct.
    pub free_red: Vec<u32>,
    /// Upper block pattern of S: row `a` holds the columns
    /// `block_col[row_start[a]..row_start[a + 1]]`, ascending, `a` first.
    pub row_start: Vec<usize>,
    /// See `row_start`.
    pub block_col: Vec<u32>,
    /// Per slot: start of its values (t_a × t_b, column-major) in S.
    pub slot_offset: Vec<usize>,
    /// Boundaries of the groups in parts of about equal work (threads).
    pub group_parts: Vec<usize>,
    /// Boundaries of the reduced rows in parts of about equal Schur work.
    pub row_parts: Vec<usize>,
    /// Residual components in all.
    pub num_residual_values: usize,
    /// Set when every residual of a group has one shape (BAL's): see [`Uniform`].
    pub uniform: Option<Uniform>,
}

/// Every residual of a group has m rows and exactly two blocks with
/// unknowns, one reduced block of t unknowns and the group's eliminated
/// block, in the same order: the assembly then runs fixed-size kernels
/// residual by residual without looking at blocks (Ceres'
/// `DetectStructure` and its specialised Schur eliminators).
#[derive(Debug, Clone)]
pub(crate) struct Uniform {
    pub m: usize,
    pub t: usize,
    /// The reduced block's Jacobian comes first in the store.
    pub reduced_first: bool,
    /// Per group position: the reduced index of the residual's block.
    pub reduced: Vec<u32>,
    /// Per group position: the block's index in its group's `gred`.
    pub local: Vec<u32>,
}

impl Uniform {
    /// `(J_a, J_e)` of one residual's Jacobians `jac` (m × (t + e), in the
    /// residual's block order), `reduced_len` = m·t.
    #[inline(always)]
    pub fn split<'j>(&self, jac: &'j [f64], reduced_len: usize) -> (&'j [f64], &'j [f64]) {
        if self.reduced_first {
            jac.split_at(reduced_len)
        } else {
            let (je, ja) = jac.split_at(jac.len() - reduced_len);
            (ja, je)
        }
    }

    /// The shape of the group residuals of `st`, if they share one.
    fn detect(problem: &Problem, st: &Structure) -> Option<Uniform> {
        let n = st.group_start[st.ne()];
        let (mut shape, mut reduced, mut local) = (None, Vec::with_capacity(n), Vec::with_capacity(n));
        for pos in 0..n {
            let r = st.order[pos];
            let m = st.res_offset[pos + 1] - st.res_offset[pos];
            let base = problem.residual_start[r];
            let (mut seen, mut count) = ([(0, 0); 2], 0);
            for (i, &BlockId(b)) in problem.residual_blocks(ResidualId(r)).iter().enumerate() {
                if st.tangent[b] > 0 {
                    if count == 2 {
                        return None;
                    }
                    seen[count] = (b, i);
                    count += 1;
                }
            }
            if count != 2 {
                return None;
            }
            let [(b0, i0), (b1, i1)] = seen;
            let (reduced_first, (b, i)) = match (st.reduced_of[b0] != NONE, st.reduced_of[b1] != NONE) {
                (true, false) => (true, (b0, i0)),
                (false, true) => (false, (b1, i1)),
                _ => return None,
            };
            let this = (m, st.tangent[b], reduced_first);
            if *shape.get_or_insert(this) != this {
                return None;
            }
            reduced.push(st.reduced_of[b]);
            local.push(st.local[base + i]);
        }
        let (m, t, reduced_first) = shape?;
        Some(Uniform {
            m,
            t,
            reduced_first,
            reduced,
            local,
        })
    }
}

/// Offset of pair (a, b ≥ a) among k(k+1)/2.
#[inline]
pub(crate) fn pair_index(a: usize, b: usize, k: usize) -> usize {
    a * (2 * k - a + 1) / 2 + (b - a)
}

impl Structure {
    /// Analyses `problem`: every residual may touch at most one eliminated
    /// block, and every eliminated block has the same tangent size (≤ 3).
    pub fn new(problem: &Problem) -> Result<Self, LsqError> {
        let nb = problem.num_blocks();
        let tangent: Vec<usize> = problem.manifolds.iter().map(|m| m.tangent()).collect();
        let identity: Vec<bool> = problem.manifolds.iter().map(|m| m.is_identity()).collect();
        let tangent_to_ambient: Vec<Vec<usize>> = problem.manifolds.iter().map(|m| m.tangent_to_ambient()).collect();
        let mut reduced_of = vec![NONE; nb];
        let mut elim_of = vec![NONE; nb];
        let mut reduced = Vec::new();
        let mut reduced_offset = vec![0];
        let mut elim = Vec::new();
        let mut e = 0;
        for b in 0..nb {
            let t = tangent[b];
            if t == 0 {
                continue;
            }
            if problem.eliminate[b] {
                if e == 0 {
                    e = t;
                }
                if t != e || t > MAX_ELIMINATED {
                    return Err(LsqError::EliminatedBlockSizes {
                        block: BlockId(b),
                        size: t,
                        expected: e.min(MAX_ELIMINATED),
                    });
                }
                elim_of[b] = elim.len() as u32;
                elim.push(b);
            } else {
                reduced_of[b] = reduced.len() as u32;
                reduced.push(b);
                reduced_offset.push(reduced_offset[reduced_offset.len() - 1] + t);
            }
        }
        let (ne, nred) = (elim.len(), reduced.len());
        if reduced.len() >= NONE as usize || elim.len() >= NONE as usize {
            return Err(LsqError::TooLarge);
        }

        // Residuals grouped by their eliminated block (counting sort).
        let nres = problem.num_residual_blocks();
        let mut group_of = vec![NONE; nres];
        let mut count = vec![0usize; ne + 1];
        for r in 0..nres {
            let mut g = NONE;
            for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
                if b >= nb {
                    return Err(LsqError::UnknownBlock {
                        residual: ResidualId(r),
                        block: BlockId(b),
                    });
                }
                let eb = elim_of[b];
                if eb != NONE {
                    if g != NONE && g != eb {
                        return Err(LsqError::TwoEliminatedBlocks {
                            residual: ResidualId(r),
                        });
                    }
                    g = eb;
                }
            }
            group_of[r] = g;
            count[if g == NONE { ne } else { g as usize }] += 1;
        }
        let direct: Vec<bool> = (0..nres)
            .map(|r| {
                problem
                    .residual_blocks(ResidualId(r))
                    .iter()
                    .all(|b| tangent[b.0] == 0 || identity[b.0])
            })
            .collect();
        let mut group_start = vec![0usize; ne + 2];
        for g in 0..=ne {
            group_start[g + 1] = group_start[g] + count[g];
        }
        let mut fill = group_start.clone();
        let mut order = vec![0usize; nres];
        for r in 0..nres {
            let g = if group_of[r] == NONE { ne } else { group_of[r] as usize };
            order[fill[g]] = r;
            fill[g] += 1;
        }
        group_start.truncate(ne + 1);
        let mut res_offset = Vec::with_capacity(nres + 1);
        let mut jac_offset = Vec::with_capacity(nres + 1);
        let mut position = vec![0usize; nres];
        let (mut ro, mut jo) = (0usize, 0usize);
        for (pos, &r) in order.iter().enumerate() {
            position[r] = pos;
            let m = problem.costs[r].num_residuals();
            res_offset.push(ro);
            jac_offset.push(jo);
            ro += m;
            jo += m * problem
                .residual_blocks(ResidualId(r))
                .iter()
                .map(|b| tangent[b.0])
                .sum::<usize>();
        }
        res_offset.push(ro);
        jac_offset.push(jo);

        // Per group: its reduced blocks.
        let mut gred_start = Vec::with_capacity(ne + 1);
        let mut gred: Vec<u32> = Vec::new();
        gred_start.push(0);
        let mut scratch: Vec<u32> = Vec::new();
        for g in 0..ne {
            scratch.clear();
            for &r in &order[group_start[g]..group_start[g + 1]] {
                for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
                    if reduced_of[b] != NONE {
                        scratch.push(reduced_of[b]);
                    }
                }
            }
            scratch.sort_unstable();
            scratch.dedup();
            gred.extend_from_slice(&scratch);
            gred_start.push(gred.len());
        }
        let mut w_offset = Vec::with_capacity(gred.len() + 1);
        let mut wo = 0;
        for &a in &gred {
            w_offset.push(wo);
            wo += tangent[reduced[a as usize]] * e;
        }
        w_offset.push(wo);
        // Local positions of every residual's blocks.
        let mut local = vec![NONE; problem.residual_blocks.len()];
        let mut free_red_start = Vec::new();
        let mut free_red: Vec<u32> = Vec::new();
        for (g, w) in group_start.windows(2).enumerate() {
            let gr = &gred[gred_start[g]..gred_start[g + 1]];
            for &r in &order[w[0]..w[1]] {
                for i in problem.residual_start[r]..problem.residual_start[r + 1] {
                    let b = problem.residual_blocks[i].0;
                    let a = reduced_of[b];
                    if a != NONE {
                        local[i] = gr.partition_point(|&x| x < a) as u32;
                    }
                }
            }
        }
        let free = &order[group_start[ne]..];
        for &r in free {
            free_red_start.push(free_red.len());
            scratch.clear();
            for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
                if reduced_of[b] != NONE {
                    scratch.push(reduced_of[b]);
                }
            }
            scratch.sort_unstable();
            scratch.dedup();
            for i in problem.residual_start[r]..problem.residual_start[r + 1] {
                let a = reduced_of[problem.residual_blocks[i].0];
                if a != NONE {
                    local[i] = scratch.partition_point(|&x| x < a) as u32;
                }
            }
            free_red.extend_from_slice(&scratch);
        }
        free_red_start.push(free_red.len());

        // The block pattern of S: the diagonal, every pair in a group, every
        // pair in a free residual.
        let mut rows: Vec<Vec<u32>> = (0..nred).map(|a| vec![a as u32]).collect();
        for g in 0..ne {
            let gr = &gred[gred_start[g]..gred_start[g + 1]];
            for (i, &a) in gr.iter().enumerate() {
                rows[a as usize].extend_from_slice(&gr[i + 1..]);
            }
        }
        for f in 0..free.len() {
            let fr = &free_red[free_red_start[f]..free_red_start[f + 1]];
            for &a in fr {
                for &b in fr {
                    if b > a {
                        rows[a as usize].push(b);
                    }
                }
            }
        }
        let mut row_start = Vec::with_capacity(nred + 1);
        let mut block_col = Vec::new();
        row_start.push(0);
        for row in &mut rows {
            row[1..].sort_unstable();
            let mut last = NONE;
            for &c in row.iter() {
                if c != last {
                    block_col.push(c);
                    last = c;
                }
            }
            row_start.push(block_col.len());
            *row = Vec::new();
        }
        drop(rows);
        let t_red = |a: u32| tangent[reduced[a as usize]];
        let mut slot_offset = Vec::with_capacity(block_col.len() + 1);
        let mut so = 0;
        for a in 0..nred {
            for &b in &block_col[row_start[a]..row_start[a + 1]] {
                slot_offset.push(so);
                so += t_red(a as u32) * t_red(b);
            }
        }
        slot_offset.push(so);
        let slot = |a: u32, b: u32| -> u32 {
            let (a, b) = if a <= b { (a, b) } else { (b, a) };
            let cols = &block_col[row_start[a as usize]..row_start[a as usize + 1]];
            // Present by construction.
            (row_start[a as usize] + cols.partition_point(|&c| c < b)) as u32
        };
        let mut pair_start = Vec::with_capacity(ne + 1);
        let mut pair_slot = Vec::new();
        for g in 0..ne {
            pair_start.push(pair_slot.len());
            let gr = &gred[gred_start[g]..gred_start[g + 1]];
            for (i, &a) in gr.iter().enumerate() {
                for &b in &gr[i..] {
                    pair_slot.push(slot(a, b));
                }
            }
        }
        pair_start.push(pair_slot.len());
        let mut free_pair_start = Vec::with_capacity(free.len() + 1);
        let mut free_pair_slot = Vec::new();
        for f in 0..free.len() {
            free_pair_start.push(free_pair_slot.len());
            let fr = &free_red[free_red_start[f]..free_red_start[f + 1]];
            for (i, &a) in fr.iter().enumerate() {
                for &b in &fr[i..] {
                    free_pair_slot.push(slot(a, b));
                }
            }
        }
        free_pair_start.push(free_pair_slot.len());

        let threads = rayon::current_num_threads().max(1);
        let group_work: Vec<u64> = (0..ne)
            .map(|g| (group_start[g + 1] - group_start[g]) as u64 + 1)
            .collect();
        // A fixed number of parts, whatever the threads: sums over parts
        // then come in the same order, and results do not depend on threads.
        let group_parts = partition(&group_work, PARTS);
        let mut row_work = vec![1u64; nred];
        for g in 0..ne {
            let gr = &gred[gred_start[g]..gred_start[g + 1]];
            let k = gr.len() as u64;
            for (i, &a) in gr.iter().enumerate() {
                row_work[a as usize] += (k - i as u64) * t_red(a) as u64;
            }
        }
        let row_parts = partition(&row_work, 2 * threads);
        let mut st = Structure {
            tangent,
            identity,
            tangent_to_ambient,
            direct,
            reduced_of,
            elim_of,
            reduced,
            reduced_offset,
            elim,
            e,
            order,
            group_start,
            res_offset,
            jac_offset,
            position,
            gred_start,
            gred,
            w_offset,
            pair_start,
            pair_slot,
            local,
            free_pair_start,
            free_pair_slot,
            free_red_start,
            free_red,
            row_start,
            block_col,
            slot_offset,
            group_parts,
            row_parts,
            num_residual_values: ro,
            uniform: None,
        };
        st.uniform = Uniform::detect(problem, &st);
        Ok(st)
    }

    /// Number of reduced unknowns (size of S).
    pub fn nr(&self) -> usize {
        self.reduced_offset[self.reduced_offset.len() - 1]
    }

    /// Number of eliminated blocks.
    pub fn ne(&self) -> usize {
        self.elim.len()
    }

    /// Tangent size of reduced block `a`.
    #[inline]
    pub fn t_red(&self, a: usize) -> usize {
        self.tangent[self.reduced[a]]
    }

    /// The free residuals (touching reduced blocks only), in order.
    pub fn free(&self) -> &[usize] {
        &self.order[self.group_start[self.ne()]..]
    }

    /// Total tangent size (all unknowns' degrees of freedom).
    pub fn total_tangent(&self) -> usize {
        self.nr() + self.e * self.ne()
    }

    /// The (block, tangent component) of every reduced scalar unknown.
    pub fn reduced_params(&self) -> Vec<(usize, usize)> {
        let mut p = Vec::with_capacity(self.nr());
        for &b in &self.reduced {
            p.extend((0..self.tangent[b]).map(|c| (b, c)));
        }
        p
    }
}

/// Boundaries `b[0] = 0 ≤ … ≤ b[parts] = n` cutting `work` into runs of
/// about equal sums.
pub(crate) fn partition(work: &[u64], parts: usize) -> Vec<usize> {
    let total: u64 = work.iter().sum();
    let parts = parts.max(1);
    let mut bounds = vec![0];
    let mut acc = 0u64;
    for (i, &w) in work.iter().enumerate() {
        acc += w;
        let k = bounds.len() as u64;
        if bounds.len() < parts && acc * parts as u64 >= total * k {
            bounds.push(i + 1);
        }
    }
    while bounds.len() <= parts {
        bounds.push(work.len());
    }
    bounds.dedup();
    if bounds.len() == 1 {
        bounds.push(work.len());
    }
    bounds
}
