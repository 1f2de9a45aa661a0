//! How a parameter block is updated: its ambient values x, its tangent
//! increments δ, and the map between them (Ceres' manifolds).

use nalgebra::DMatrix;

/// The update rule of a parameter block.
///
/// - `Euclidean`: `x ⊕ δ = x + E δ`, E selecting the components that are not
///   fixed.
/// - `EuclideanQuaternion`: the first `fixed.len()` components Euclidean as
///   above, the last four a quaternion q updated in the 3-dimensional
///   subspace orthogonal to it, `q ⊕ δ = normalise(q + B δ)` with B an
///   orthonormal basis of q⊥. This imposes the condition `q · dq = 0`
///   rigorously: four unknowns, one condition, three degrees of freedom.
#[derive(Debug, Clone, PartialEq)]
pub enum Manifold {
    /// A vector space; `fixed[i]` holds component i constant.
    Euclidean {
        /// Per ambient component: held constant?
        fixed: Vec<bool>,
    },
    /// A vector space whose `dependent` components move with a leader:
    /// `x ⊕ δ = x + E δ` with `E[dependent, leader's column] = ratio`, so
    /// that `x_dependent / x_leader` stays the ratio it starts with (a
    /// camera's fy tied to fx, OpenCV's `CALIB_FIX_ASPECT_RATIO`). A
    /// dependent component is marked fixed: it is no unknown of its own.
    Tied {
        /// Per ambient component: held constant (or dependent)?
        fixed: Vec<bool>,
        /// `(dependent, leader, ratio)`: the leader free, the dependent fixed.
        ties: Vec<(usize, usize, f64)>,
    },
    /// Euclidean components followed by a unit quaternion.
    EuclideanQuaternion {
        /// Per Euclidean component: held constant?
        fixed: Vec<bool>,
        /// The whole quaternion held constant?
        quaternion_fixed: bool,
    },
}

impl Manifold {
    /// A free vector space of dimension n.
    pub fn euclidean(n: usize) -> Self {
        Manifold::Euclidean { fixed: vec![false; n] }
    }

    /// Number of ambient values.
    pub fn ambient(&self) -> usize {
        match self {
            Manifold::Euclidean { fixed } | Manifold::Tied { fixed, .. } => fixed.len(),
            Manifold::EuclideanQuaternion { fixed, .. } => fixed.len() + 4,
        }
    }

    /// Number of unknowns as the chapter counts them (ambient minus fixed;
    /// a free quaternion counts four).
    pub fn unknowns(&self) -> usize {
        match self {
            Manifold::Euclidean { fixed } | Manifold::Tied { fixed, .. } => fixed.iter().filter(|f| !**f).count(),
            Manifold::EuclideanQuaternion {
                fixed,
                quaternion_fixed,
            } => fixed.iter().filter(|f| !**f).count() + if *quaternion_fixed { 0 } else { 4 },
        }
    }

    /// Number of condition equations between the unknowns (1 per free quaternion).
    pub fn conditions(&self) -> usize {
        match self {
            Manifold::EuclideanQuaternion {
                quaternion_fixed: false,
                ..
            } => 1,
            _ => 0,
        }
    }

    /// Degrees of freedom: `unknowns − conditions`, the size of δ.
    pub fn tangent(&self) -> usize {
        self.unknowns() - self.conditions()
    }

    /// For each tangent component, the ambient component it moves (the
    /// first of the quaternion for its three), for naming and scaling.
    pub fn tangent_to_ambient(&self) -> Vec<usize> {
        let free = |fixed: &[bool]| {
            fixed
                .iter()
                .enumerate()
                .filter(|(_, f)| !**f)
                .map(|(i, _)| i)
                .collect::<Vec<_>>()
        };
        match self {
            Manifold::Euclidean { fixed } | Manifold::Tied { fixed, .. } => free(fixed),
            Manifold::EuclideanQuaternion {
                fixed,
                quaternion_fixed,
            } => {
                let mut v = free(fixed);
                if !quaternion_fixed {
                    v.extend([fixed.len() + 1, fixed.len() + 2, fixed.len() + 3]);
                }
                v
            }
        }
    }

    /// Is `∂x/∂δ` the identity (a vector space with nothing fixed)?
    pub fn is_identity(&self) -> bool {
        matches!(self, Manifold::Euclidean { fixed } if fixed.iter().all(|f| !f))
    }

    /// `∂x/∂δ` at x (ambient × tangent).
    pub fn plus_jacobian(&self, x: &[f64]) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.ambient(), self.tangent());
        let fixed = match self {
            Manifold::Euclidean { fixed }
            | Manifold::Tied { fixed, .. }
            | Manifold::EuclideanQuaternion { fixed, .. } => fixed,
        };
        let mut col = 0;
        for (i, f) in fixed.iter().enumerate() {
            if !f {
                p[(i, col)] = 1.0;
                col += 1;
            }
        }
        for (dependent, c, ratio) in self.tie_columns() {
            p[(dependent, c)] = ratio;
        }
        if let Manifold::EuclideanQuaternion {
            fixed,
            quaternion_fixed: false,
        } = self
        {
            let k = fixed.len();
            let b = quaternion_complement(&x[k..k + 4]);
            for r in 0..4 {
                for c in 0..3 {
                    p[(k + r, col + c)] = b[r][c];
                }
            }
        }
        p
    }

    /// The tangent Jacobian `J P` of an ambient Jacobian `J` (m × ambient,
    /// row-major) at x, into `out` (m × tangent, row-major), with
    /// `P = ∂x/∂δ`: fixed components drop out, a quaternion's four columns
    /// become three through its complement basis.
    pub fn tangent_jacobian(&self, x: &[f64], ambient: &[f64], m: usize, out: &mut [f64]) {
        let (a, t) = (self.ambient(), self.tangent());
        let fixed = match self {
            Manifold::Euclidean { fixed }
            | Manifold::Tied { fixed, .. }
            | Manifold::EuclideanQuaternion { fixed, .. } => fixed,
        };
        for i in 0..m {
            let row = &ambient[i * a..(i + 1) * a];
            let o = &mut out[i * t..(i + 1) * t];
            let mut col = 0;
            for (k, f) in fixed.iter().enumerate() {
                if !f {
                    o[col] = row[k];
                    col += 1;
                }
            }
            for (dependent, c, ratio) in self.tie_columns() {
                o[c] += ratio * row[dependent];
            }
            if let Manifold::EuclideanQuaternion {
                fixed,
                quaternion_fixed: false,
            } = self
            {
                let k = fixed.len();
                let b = quaternion_complement(&x[k..k + 4]);
                for c in 0..3 {
                    o[col + c] = (0..4).map(|r| row[k + r] * b[r][c]).sum();
                }
            }
        }
    }

    /// Per tie: the dependent ambient component, its leader's tangent
    /// column and the ratio (a leader that is fixed ties nothing).
    fn tie_columns(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let (fixed, ties): (&[bool], &[(usize, usize, f64)]) = match self {
            Manifold::Tied { fixed, ties } => (fixed, ties),
            _ => (&[], &[]),
        };
        ties.iter().filter_map(move |&(dependent, leader, ratio)| {
            let free = !*fixed.get(leader)?;
            free.then(|| (dependent, fixed[..leader].iter().filter(|f| !**f).count(), ratio))
        })
    }

    /// `x ⊕ δ` into `out`.
    pub fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        let fixed = match self {
            Manifold::Euclidean { fixed }
            | Manifold::Tied { fixed, .. }
            | Manifold::EuclideanQuaternion { fixed, .. } => fixed,
        };
        let mut col = 0;
        for (i, f) in fixed.iter().enumerate() {
            if !f {
                out[i] += delta[col];
                col += 1;
            }
        }
        for (dependent, c, ratio) in self.tie_columns() {
            out[dependent] += ratio * delta[c];
        }
        if let Manifold::EuclideanQuaternion {
            fixed,
            quaternion_fixed: false,
        } = self
        {
            let k = fixed.len();
            let b = quaternion_complement(&x[k..k + 4]);
            let mut q = [0.0; 4];
            for r in 0..4 {
                q[r] = x[k + r] + (0..3).map(|c| b[r][c] * delta[col + c]).sum::<f64>();
            }
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            for r in 0..4 {
                out[k + r] = q[r] / n;
            }
        }
    }
}

/// An orthonormal basis (4 × 3, columns) of the complement of a unit
/// quaternion q: the columns of the quaternion-multiplication matrix of q
/// other than q itself, which are orthonormal and orthogonal to q.
fn quaternion_complement(q: &[f64]) -> [[f64; 3]; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [a, b, c, d] = [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
    [[-b, -c, -d], [a, -d, c], [d, a, -b], [-c, b, a]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tied_component_moves_with_its_leader_in_every_map() {
        // [fx, fy, cx] with fy = 0.99 fx, cx free.
        let m = Manifold::Tied {
            fixed: vec![false, true, false],
            ties: vec![(1, 0, 0.99)],
        };
        assert_eq!((m.unknowns(), m.tangent(), m.conditions()), (2, 2, 0));
        let x = [1000.0, 990.0, 500.0];
        let mut out = [0.0; 3];
        m.plus(&x, &[10.0, -1.0], &mut out);
        assert_eq!(out, [1010.0, 990.0 + 9.9, 499.0]);
        let p = m.plus_jacobian(&x);
        assert_eq!(p, DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.99, 0.0, 0.0, 1.0]));
        // J P for J = [a, b, c]: [a + 0.99 b, c].
        let mut t = [0.0; 2];
        m.tangent_jacobian(&x, &[2.0, 3.0, 5.0], 1, &mut t);
        assert_eq!(t, [2.0 + 0.99 * 3.0, 5.0]);
        assert!(!m.is_identity());
    }

    #[test]
    fn quaternion_complement_is_orthonormal_and_orthogonal_to_q() {
        let q = [0.5, -0.5, 0.1, (1.0f64 - 0.51).sqrt()];
        let b = quaternion_complement(&q);
        for i in 0..3 {
            let dot_q: f64 = (0..4).map(|r| b[r][i] * q[r]).sum();
            assert!(dot_q.abs() < 1e-15);
            for j in 0..3 {
                let d: f64 = (0..4).map(|r| b[r][i] * b[r][j]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn counts_and_plus() {
        let m = Manifold::EuclideanQuaternion {
            fixed: vec![false, true, false],
            quaternion_fixed: false,
        };
        assert_eq!((m.ambient(), m.unknowns(), m.conditions(), m.tangent()), (7, 6, 1, 5));
        let x = [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0];
        let mut out = [0.0; 7];
        m.plus(&x, &[0.5, -1.0, 0.0, 0.0, 0.0], &mut out);
        assert_eq!(&out[..3], &[1.5, 2.0, 2.0]);
        assert_eq!(&out[3..], &[1.0, 0.0, 0.0, 0.0]);
        let p = m.plus_jacobian(&x);
        assert_eq!((p.nrows(), p.ncols()), (7, 5));
        assert_eq!(m.tangent_to_ambient(), vec![0, 2, 4, 5, 6]);
    }
}
