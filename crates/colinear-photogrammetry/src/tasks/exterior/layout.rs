//! The structure-of-arrays layout of the fast resection: control points in
//! blocks of four lanes, their rows in the camera frame, the work arrays,
//! and the four-lane arithmetic the kernels share.

use colinear_geometry::distortion::BrownArithmetic;
use colinear_geometry::{Vector2, Vector3};

/// Points per block of the structure-of-arrays layout: every quantity of a
/// block in its own `[f64; L]`, one vector register of AVX2. The kernels
/// work on whole blocks (see [`four_lanes`]).
pub(super) const L: usize = 4;
pub(super) type Lanes = [f64; L];

/// `L` control points and their photo coordinates. A short last block is
/// padded with copies of the first point at weight 0.
#[derive(Clone, Copy)]
pub(super) struct InputBlock {
    pub(super) point: [Lanes; 3],
    pub(super) xy: [Lanes; 2],
    pub(super) weight: Lanes,
}

/// One linearisation of a block in the camera frame: the rows
/// `bᵢ = Dᵢ [[pᵢ]×, −I]` (`Dᵢ = ∂(x, y)/∂p`, p the point in the camera frame)
/// and the residuals computed − measured (both times the weight), and the
/// depth (z in the camera frame) of each point.
///
/// The rows of the unknowns (ω, φ, κ, X0, Y0, Z0) are `aᵢ = bᵢ T` with the
/// per-iteration `T = diag(Ξ, Rᵀ)` (`Ξ` = [ξ_ω ξ_φ ξ_κ]), so the sums over
/// the points are taken in this frame (`N = Tᵀ (Σ bᵢᵀbᵢ) T`) and the points
/// never pay for the transformation.
#[derive(Clone, Copy)]
pub(super) struct RowBlock {
    pub(super) b: [[Lanes; 6]; 2],
    pub(super) v: [Lanes; 2],
    pub(super) depth: Lanes,
}

pub(super) const ZERO_ROWS: RowBlock = RowBlock {
    b: [[[0.0; L]; 6]; 2],
    v: [[0.0; L]; 2],
    depth: [-1.0; L],
};

/// Work arrays of one resection, reused across the photos of a thread.
#[derive(Default)]
pub(super) struct Scratch {
    pub(super) input: Vec<InputBlock>,
    pub(super) rows: Vec<RowBlock>,
    pub(super) leverage: Vec<[Lanes; 2]>,
}

impl Scratch {
    pub(super) fn load(&mut self, points: &[Vector3], xy: &[Vector2<f64>]) {
        let blocks = points.len().div_ceil(L);
        self.input.clear();
        self.input.extend((0..blocks).map(|b| {
            let mut block = InputBlock {
                point: [[0.0; L]; 3],
                xy: [[0.0; L]; 2],
                weight: [0.0; L],
            };
            for l in 0..L {
                let (i, w) = if b * L + l < points.len() {
                    (b * L + l, 1.0)
                } else {
                    (0, 0.0)
                };
                for k in 0..3 {
                    block.point[k][l] = points[i][k];
                }
                block.xy[0][l] = xy[i].x;
                block.xy[1][l] = xy[i].y;
                block.weight[l] = w;
            }
            block
        }));
        // Every lane is written before it is read; only grow.
        if self.rows.len() < blocks {
            self.rows.resize(blocks, ZERO_ROWS);
        }
    }
}

/// A block's lanes as one vector of `S` (which has four f64 lanes).
#[inline(always)]
pub(super) fn to_simd<S: pulp::Simd>(a: &Lanes) -> S::f64s {
    pulp::bytemuck::cast(*a)
}

/// One vector of `S` as a block's lanes.
#[inline(always)]
pub(super) fn from_simd<S: pulp::Simd>(a: S::f64s) -> Lanes {
    pulp::bytemuck::cast(a)
}

/// Runs `kernel` with `simd` when it has four f64 lanes (x86-64 with AVX2),
/// else with pulp's portable four-lane emulation: the kernels are written
/// once, for four lanes, and give the same bits on both (fused multiply-adds
/// in both, the same order of sums).
macro_rules! four_lanes {
    ($simd:expr, $kernel:ident ( $($arg:expr),* $(,)? )) => {
        if S::F64_LANES == L {
            $kernel($simd, $($arg),*)
        } else {
            $kernel(pulp::Scalar256b, $($arg),*)
        }
    };
}

/// Four lanes of a vector unit as the arithmetic of the Brown formula
/// ([`brown_correction`]), with fused multiply-adds.
#[derive(Clone, Copy)]
pub(super) struct Lane<S: pulp::Simd> {
    pub(super) simd: S,
    pub(super) v: S::f64s,
}

impl<S: pulp::Simd> BrownArithmetic for Lane<S> {
    #[inline(always)]
    fn lit(self, v: f64) -> Self {
        Lane {
            simd: self.simd,
            v: self.simd.splat_f64s(v),
        }
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Lane {
            simd: self.simd,
            v: self.simd.add_f64s(self.v, o.v),
        }
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Lane {
            simd: self.simd,
            v: self.simd.mul_f64s(self.v, o.v),
        }
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        Lane {
            simd: self.simd,
            v: self.simd.mul_add_f64s(self.v, a.v, b.v),
        }
    }
}
