//! The chapter's verdict on an adjustment by its counts.

/// How an adjustment ended. Shared by every task built on the engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Fewer equations than unknowns (or a datum defect): no unique solution.
    NotSolvable,
    /// As many equations as unknowns (redundancy r = 0): a solution, but
    /// sigma0 and the residuals cannot be estimated or checked.
    SolvableNotControllable,
    /// Redundancy r > 0: the solution can be checked.
    Controllable,
}

impl Verdict {
    /// The chapter's classification by counts: `equations` n, `unknowns` u.
    ///
    /// ```
    /// use colinear_lsq::Verdict;
    /// assert_eq!(Verdict::from_counts(24, 27), Verdict::NotSolvable);
    /// assert_eq!(Verdict::from_counts(12, 12), Verdict::SolvableNotControllable);
    /// assert_eq!(Verdict::from_counts(16, 15), Verdict::Controllable);
    /// ```
    pub fn from_counts(equations: usize, unknowns: usize) -> Self {
        match equations.cmp(&unknowns) {
            std::cmp::Ordering::Less => Verdict::NotSolvable,
            std::cmp::Ordering::Equal => Verdict::SolvableNotControllable,
            std::cmp::Ordering::Greater => Verdict::Controllable,
        }
    }

    /// `not_solvable`, `solvable_not_controllable` or `controllable`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::NotSolvable => "not_solvable",
            Verdict::SolvableNotControllable => "solvable_not_controllable",
            Verdict::Controllable => "controllable",
        }
    }
}
