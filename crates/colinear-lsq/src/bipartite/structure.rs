//! The sparsity of a bipartite problem, analysed once: observations grouped
//! by point (sorted by camera inside each point), the block pattern of the
//! reduced camera system `S` (upper triangle, one row per camera, diagonal
//! first), and for every point the slot in `S` of each of its observation
//! pairs, so that the numeric Schur complement needs no search.

use crate::LsqError;

/// See the module documentation.
#[derive(Debug, Clone)]
pub struct BipartiteStructure {
    /// Cameras (reduced blocks).
    pub num_cameras: usize,
    /// Points (eliminated blocks).
    pub num_points: usize,
    /// Observations of point `i`: positions `point_start[i]..point_start[i+1]`.
    pub(crate) point_start: Vec<usize>,
    /// Per position: the caller's observation index.
    pub(crate) obs_index: Vec<usize>,
    /// Per position: the camera.
    pub(crate) obs_camera: Vec<u32>,
    /// Upper block pattern of S: row `j` holds the columns
    /// `block_col[row_start[j]..row_start[j+1]]`, ascending, `j` first.
    pub(crate) row_start: Vec<usize>,
    pub(crate) block_col: Vec<u32>,
    /// Per point, the slot of every pair (a ≤ b) of its positions, row by
    /// row: `pair_slot[pair_start[i] + a·k − a(a−1)/2 + (b − a)]`.
    pub(crate) pair_start: Vec<usize>,
    pub(crate) pair_slot: Vec<u32>,
}

impl BipartiteStructure {
    /// Analyses `observations` = (camera, point) per residual.
    pub fn new(num_cameras: usize, num_points: usize, observations: &[(usize, usize)]) -> Result<Self, LsqError> {
        if num_cameras >= u32::MAX as usize || observations.len() >= u32::MAX as usize {
            return Err(LsqError::LinearAlgebra {
                what: "more than 2³² cameras or observations".into(),
            });
        }
        for (k, &(c, p)) in observations.iter().enumerate() {
            if c >= num_cameras || p >= num_points {
                return Err(LsqError::ObservationOutOfRange {
                    observation: k,
                    camera: c,
                    point: p,
                });
            }
        }
        let mut order: Vec<usize> = (0..observations.len()).collect();
        order.sort_by_key(|&k| (observations[k].1, observations[k].0, k));
        let mut point_start = vec![0usize; num_points + 1];
        for &(_, p) in observations {
            point_start[p + 1] += 1;
        }
        for i in 0..num_points {
            point_start[i + 1] += point_start[i];
        }
        let obs_camera: Vec<u32> = order.iter().map(|&k| observations[k].0 as u32).collect();
        // Block pattern: the diagonal and every co-observing camera pair.
        let mut rows: Vec<Vec<u32>> = (0..num_cameras).map(|j| vec![j as u32]).collect();
        for i in 0..num_points {
            let cams = &obs_camera[point_start[i]..point_start[i + 1]];
            for (a, &ca) in cams.iter().enumerate() {
                for &cb in &cams[a + 1..] {
                    if cb != ca {
                        rows[ca as usize].push(cb);
                    }
                }
            }
        }
        let mut row_start = Vec::with_capacity(num_cameras + 1);
        let mut block_col = Vec::new();
        row_start.push(0);
        for row in &mut rows {
            row[1..].sort_unstable();
            let mut last = u32::MAX;
            for &c in row.iter() {
                if c != last {
                    block_col.push(c);
                    last = c;
                }
            }
            row_start.push(block_col.len());
        }
        drop(rows);
        let slot = |a: u32, b: u32| -> u32 {
            let cols = &block_col[row_start[a as usize]..row_start[a as usize + 1]];
            // Present by construction.
            (row_start[a as usize] + cols.partition_point(|&c| c < b)) as u32
        };
        let mut pair_start = Vec::with_capacity(num_points + 1);
        let mut pair_slot = Vec::new();
        pair_start.push(0);
        for i in 0..num_points {
            let cams = &obs_camera[point_start[i]..point_start[i + 1]];
            for (a, &ca) in cams.iter().enumerate() {
                for &cb in &cams[a..] {
                    pair_slot.push(slot(ca, cb));
                }
            }
            pair_start.push(pair_slot.len());
        }
        Ok(BipartiteStructure {
            num_cameras,
            num_points,
            point_start,
            obs_index: order,
            obs_camera,
            row_start,
            block_col,
            pair_start,
            pair_slot,
        })
    }

    /// Blocks in the upper triangle of S (diagonal included).
    pub fn num_blocks(&self) -> usize {
        self.block_col.len()
    }

    /// Splits the camera rows into `parts` contiguous ranges of about equal
    /// Schur work (pairs whose first camera is in the range).
    pub(crate) fn row_partition(&self, parts: usize) -> Vec<usize> {
        let mut work = vec![0u64; self.num_cameras];
        for i in 0..self.num_points {
            let cams = &self.obs_camera[self.point_start[i]..self.point_start[i + 1]];
            let k = cams.len() as u64;
            for (a, &c) in cams.iter().enumerate() {
                work[c as usize] += k - a as u64 + 1;
            }
        }
        partition(&work, parts)
    }

    /// Splits the points into `parts` contiguous ranges of about equal
    /// observation counts.
    pub(crate) fn point_partition(&self, parts: usize) -> Vec<usize> {
        let work: Vec<u64> = (0..self.num_points)
            .map(|i| (self.point_start[i + 1] - self.point_start[i]) as u64 + 1)
            .collect();
        partition(&work, parts)
    }
}

/// Boundaries `b[0] = 0 ≤ … ≤ b[parts] = n` cutting `work` into runs of
/// about equal sums.
fn partition(work: &[u64], parts: usize) -> Vec<usize> {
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
    bounds
}
