//! The verdict of `colinear check` (before solving), also part of every
//! results file.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// What the counts and the rank analysis say before solving.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Fewer independent equations than unknowns, or a rank defect.
    NotSolvable,
    /// Solvable, but with no redundancy left to test the result.
    SolvableNotControllable,
    /// Solvable with redundancy: σ0 and data snooping are meaningful.
    Controllable,
}

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// The adjustment cannot give a meaningful result.
    Error,
    /// The result is weaker than it looks.
    Warning,
}

/// One finding of the check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Finding {
    /// Error or warning.
    pub severity: Severity,
    /// A stable name for programs (`too_few_equations`, `flat_object_field`,
    /// …; docs/adjustment.md lists them).
    pub code: String,
    /// The sentence for people, naming the photos, points or parameters.
    pub message: String,
}

/// The verdict and the counts: n, u, the conditions and r = n − u + conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Check {
    /// The verdict.
    pub verdict: Verdict,
    /// n: observation equations (2 per measured photo point, 3 per weighted
    /// control point, one per prior component).
    pub equations: usize,
    /// u: unknowns (a free quaternion counts 4).
    pub unknowns: usize,
    /// Conditions between the unknowns (1 per free quaternion).
    pub conditions: usize,
    /// r = n − u + conditions (negative when not solvable).
    pub redundancy: i64,
    /// What the check found.
    pub findings: Vec<Finding>,
}
