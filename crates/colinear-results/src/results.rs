//! The results file of `colinear adjust` (`NAME.results.json`), field by
//! field. Angles are in the project's `angle_unit` (quaternion components
//! are unitless), coordinates in object units, camera parameters in photo
//! units; every standard deviation is in the unit of its value.

use crate::{Check, Matrix, Pair, Real};
use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The largest scaled correction fell below its tolerance (converged).
    ParameterTolerance,
    /// vᵀPv stopped decreasing by more than its tolerance (converged).
    FunctionTolerance,
    /// The gradient vanished (converged).
    GradientTolerance,
    /// Nothing to estimate (converged).
    NoUnknowns,
    /// The iteration limit was reached (not converged).
    MaxIterations,
    /// No step decreased vᵀPv (not converged).
    NoDescent,
    /// The time limit was reached (not converged).
    TimeLimit,
    /// Stopped by the user (Ctrl-C; not converged).
    Interrupted,
}

impl Termination {
    /// Did the iteration converge?
    pub fn converged(self) -> bool {
        matches!(
            self,
            Termination::ParameterTolerance
                | Termination::FunctionTolerance
                | Termination::GradientTolerance
                | Termination::NoUnknowns
        )
    }
}

/// Which cofactor scale the covariances carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceScale {
    /// σ0²·Qxx, with σ0 estimated (r > 0).
    APosteriori,
    /// Qxx, with the a-priori σ0 = 1 (r = 0).
    APriori,
}

/// The angle unit of the project, in which angles are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Radians.
    Rad,
    /// Degrees.
    Deg,
    /// Gon (grads, 400 to the turn).
    Gon,
}

/// The rotation parameters of the photos.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Rotation {
    /// omega, phi, kappa (R = Rκ Rφ Rω).
    Opk,
    /// phi, omega, kappa.
    Pok,
    /// q0 (scalar), q1, q2, q3.
    Quaternion,
}

/// Where the photo residuals `vx, vy` are formed (docs/adjustment.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ResidualFrame {
    /// The predicted measurement (ideal projection, distorted) minus the
    /// measured point.
    Measured,
    /// The ideal projection minus the measured point corrected for
    /// distortion (DBAT, PhotoModeler).
    Corrected,
}

/// One iteration of the least-squares solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Iteration {
    /// 1-based.
    pub iteration: usize,
    /// vᵀPv after the step (accepted) or of the rejected trial.
    pub vtpv: Real,
    /// The largest scaled correction |dx|/(|x| + 1).
    pub max_correction: Real,
    /// The damping λ of the step.
    pub lambda: Real,
    /// Was the step applied?
    pub accepted: bool,
}

/// The two-sided χ² test of vᵀPv against r degrees of freedom.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Chi2Test {
    /// vᵀPv.
    pub statistic: Real,
    /// Degrees of freedom r.
    pub dof: Real,
    /// The test's level α.
    pub alpha: Real,
    /// χ²(α/2, r).
    pub lower: Real,
    /// χ²(1 − α/2, r).
    pub upper: Real,
    /// lower ≤ vᵀPv ≤ upper.
    pub passed: bool,
}

/// Baarda's data snooping of the photo observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Snooping {
    /// The test's level α per coordinate.
    pub alpha: Real,
    /// The critical |w|.
    pub critical_w: Real,
    /// How many observations are flagged, of all of them (in either layout).
    pub flagged: usize,
}

/// X, Y, Z in object units: a standard deviation, a difference or an RMSE.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Xyz {
    /// Along X.
    #[serde(rename = "X")]
    pub x: Real,
    /// Along Y.
    #[serde(rename = "Y")]
    pub y: Real,
    /// Along Z.
    #[serde(rename = "Z")]
    pub z: Real,
}

/// The adjusted exterior orientation of one photo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Photo {
    /// The values keyed by the names of [`Results::photo_parameters`]: the
    /// projection centre X0, Y0, Z0 and the rotation's parameters.
    #[serde(flatten)]
    pub values: IndexMap<String, Real>,
    /// Their standard deviations, under the same names.
    pub std: IndexMap<String, Real>,
    /// The correlation matrix, rows and columns in the order of
    /// [`Results::photo_parameters`].
    pub correlation: Matrix,
    /// The covariance matrix in that order (angles in `angle_unit`).
    pub covariance: Matrix,
    /// Ground X, Y corners of the part of the photo its measurements span,
    /// at the mean height of the points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint: Option<Vec<Pair<Real>>>,
}

/// A camera's description (docs/conventions.md gives each one's formula).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CameraModel {
    /// `c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect` in photo units.
    Photogrammetric,
    /// OpenCV's `fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4` in pixels.
    Opencv,
}

/// What holds an adjustment's datum (its standard deviations refer to it):
/// the control, the photos' priors and the orientation components held
/// fixed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Datum {
    /// Control points with coordinates, fixed or weighted.
    pub control_points: usize,
    /// Of those, weighted by their sigmas.
    pub weighted_control_points: usize,
    /// Photos with GNSS/IMU priors on their orientation.
    pub photos_with_priors: usize,
    /// A line scanner's orientation fixes with GNSS/IMU priors.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub fixes_with_priors: usize,
    /// Photos whose orientation is known (every component fixed).
    pub fixed_photos: Vec<String>,
    /// Components held fixed of photos otherwise adjusted, by photo.
    pub fixed_components: IndexMap<String, Vec<String>>,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Datum {
    /// In words: `12 control points (12 weighted)`, `photo A fixed; X0 of
    /// photo B fixed`; `nothing` for a free network without any.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.control_points > 0 {
            parts.push(format!(
                "{} control point{} ({} weighted)",
                self.control_points,
                if self.control_points == 1 { "" } else { "s" },
                self.weighted_control_points
            ));
        }
        if self.photos_with_priors > 0 {
            parts.push(format!("priors on {} photos", self.photos_with_priors));
        }
        if self.fixes_with_priors > 0 {
            parts.push(format!("priors on {} orientation fixes", self.fixes_with_priors));
        }
        match self.fixed_photos.len() {
            0 => {}
            1..=3 => parts.push(format!("photo {} fixed", self.fixed_photos.join(", "))),
            n => parts.push(format!("{n} photos fixed")),
        }
        for (photo, components) in &self.fixed_components {
            parts.push(format!("{} of photo {photo} fixed", components.join(", ")));
        }
        if parts.is_empty() {
            "nothing".into()
        } else {
            parts.join("; ")
        }
    }
}

/// The coordinate reference system of a project with `crs`: the photos'
/// and points' coordinates, rotations (relative to its axes at the photo),
/// standard deviations, covariances and check differences are in it, in
/// its units; the adjustment ran in the topocentric east-north-up frame at
/// `origin` (docs/formats.md). Two things stay in that local frame: the
/// full covariance (`--full-covariance`) and the cameras' correlations with
/// the photos. A geographic CRS's results have no photo footprints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Frame {
    /// The CRS as the project names it (`EPSG:32632`).
    pub crs: String,
    /// PROJ's name for it.
    pub name: String,
    /// The local frame's origin, in the CRS.
    pub origin: Xyz,
    /// The origin's geodetic latitude (degrees).
    pub latitude: Real,
    /// The origin's geodetic longitude (degrees).
    pub longitude: Real,
    /// The origin's ellipsoidal height (metres).
    pub height: Real,
}

/// The interior orientation of one camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Camera {
    /// Its model.
    pub model: CameraModel,
    /// The names of its values, in the order of its covariance.
    pub parameters: Vec<String>,
    /// The values keyed by the names of `parameters`.
    #[serde(flatten)]
    pub values: IndexMap<String, Real>,
    /// The names of the parameters that were estimated.
    pub estimated: Vec<String>,
    /// Standard deviations under the same names, null for fixed ones.
    pub std: IndexMap<String, Option<Real>>,
    /// Where any parameter is estimated: per photo of this camera (those the
    /// file holds), the correlations of the estimated parameters (rows) with
    /// the photo's parameters (columns).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation_with_photos: Option<IndexMap<String, Matrix>>,
}

/// What an object point is in the adjustment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Known coordinates, weighted or fixed: they define the datum.
    Control,
    /// Known coordinates used only to check the result.
    Check,
    /// Unknown coordinates.
    Tie,
}

/// An adjusted object point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Point {
    /// Control, check or tie.
    pub role: Role,
    /// Object X.
    #[serde(rename = "X")]
    pub x: Real,
    /// Object Y.
    #[serde(rename = "Y")]
    pub y: Real,
    /// Object Z.
    #[serde(rename = "Z")]
    pub z: Real,
    /// Standard deviations.
    pub std: Xyz,
    /// The 3×3 covariance of X, Y, Z.
    pub covariance: Matrix,
    /// How many photos observe the point.
    pub rays: usize,
    /// Check points: adjusted minus known coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check_difference: Option<Xyz>,
}

/// One strip of a line scanner block (docs/line-scanner.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Strip {
    /// Its camera's id.
    pub camera: String,
    /// Its orientation fixes, in time order.
    pub fixes: Vec<Fix>,
}

/// An adjusted orientation fix of a strip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Fix {
    /// Its time (seconds).
    pub time: Real,
    /// The values keyed by the names of [`Results::photo_parameters`]: the
    /// centre X0, Y0, Z0 and the attitude's (sensor → object) parameters.
    #[serde(flatten)]
    pub values: IndexMap<String, Real>,
    /// Adjusted minus approximate, keyed `X0, Y0, Z0` (object units) and
    /// `about_X, about_Y, about_Z`: the attitude's correction as a small
    /// rotation about the object axes, `Log(R R_approxᵀ)` (angle_unit).
    pub correction: IndexMap<String, Real>,
    /// Standard deviations under the names of `correction`; absent
    /// without covariances.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<IndexMap<String, Real>>,
}

/// One measured photo point and what the adjustment says of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Observation {
    /// Photo id; a line scanner's: the strip's.
    pub photo: String,
    /// A line scanner's: the CCD line (`y` is its focal-plane offset, `vy`
    /// the residual across it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<String>,
    /// A line scanner's: the time of the image line (seconds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Real>,
    /// Point id.
    pub point: String,
    /// Measured x in photo units.
    pub x: Real,
    /// Measured y in photo units.
    pub y: Real,
    /// Residual v = computed − measured, x.
    pub vx: Real,
    /// Residual, y.
    pub vy: Real,
    /// Redundancy numbers r_x, r_y.
    pub redundancy: Pair<Real>,
    /// Standardised residuals w_x, w_y; null where uncontrolled.
    pub w: Pair<Option<Real>>,
    /// Flagged by data snooping.
    pub flagged: bool,
}

/// The full covariance of every unknown (`--full-covariance`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FullCovariance {
    /// The unknowns, in the order of the matrix.
    pub parameters: Vec<String>,
    /// Always `internal`: radians, object units and photo units.
    pub unit: CovarianceUnit,
    /// The matrix.
    pub matrix: Matrix,
}

/// The units of the full covariance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceUnit {
    /// Radians, object units and photo units.
    Internal,
}

/// The format of the tables beside the results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TableFormat {
    /// Apache Parquet.
    Parquet,
}

/// The tables layout: the file names beside this one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Tables {
    /// Parquet.
    pub format: TableFormat,
    /// One row per photo.
    pub photos: String,
    /// One row per point.
    pub points: String,
    /// One row per observation.
    pub observations: String,
}

/// How many of how many this file holds, and how they were chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Shown {
    /// Held here.
    pub shown: usize,
    /// In the block.
    pub of: usize,
    /// How they were chosen, in words.
    pub chosen: String,
}

/// The tables layout: what this file holds of the photos, points and
/// observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Subset {
    /// Photos.
    pub photos: Shown,
    /// Points.
    pub points: Shown,
    /// Observations.
    pub observations: Shown,
}

/// The results of one adjustment (`colinear.results/2`).
///
/// When the iteration did not converge the file holds the counts,
/// `converged: false`, `termination` and the `history`, and no estimates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Results {
    /// `colinear.results/2`.
    #[schemars(extend("const" = crate::SCHEMA))]
    pub schema: String,
    /// Did the iteration converge?
    pub converged: bool,
    /// Why it stopped.
    pub termination: Termination,
    /// Accepted iterations.
    pub iterations: usize,
    /// The verdict and counts of the check.
    #[serde(flatten)]
    pub check: Check,
    /// sqrt(vᵀPv / r); null when r = 0.
    pub sigma0: Option<Real>,
    /// vᵀPv at the solution.
    pub vtpv: Real,
    /// Whether the covariances are scaled by σ0².
    pub covariance_scale: CovarianceScale,
    /// The unit of every angle in this file.
    pub angle_unit: AngleUnit,
    /// The rotation parameters of the photos.
    pub rotation: Rotation,
    /// Where `vx, vy` of the observations are formed.
    pub residual_frame: ResidualFrame,
    /// The names of a photo's values, in the order of its covariance:
    /// X0, Y0, Z0 and the rotation's parameters.
    pub photo_parameters: Vec<String>,
    /// Every iteration, accepted or not.
    pub history: Vec<Iteration>,
    /// The χ² test of vᵀPv; null when r = 0.
    pub chi2_test: Option<Chi2Test>,
    /// Data snooping.
    pub snooping: Snooping,
    /// The tables layout: the Parquet files with every photo, point and
    /// observation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tables: Option<Tables>,
    /// The tables layout: what this file holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subset: Option<Subset>,
    /// The tables layout: X0, Y0 of every photo, for the plan view.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photo_centres: Option<Vec<Pair<Real>>>,
    /// Photos by id, in the project's order.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub photos: IndexMap<String, Photo>,
    /// Cameras by id.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub cameras: IndexMap<String, Camera>,
    /// A line scanner's strips by id, in the project's order.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub strips: IndexMap<String, Strip>,
    /// Object points by id.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub points: IndexMap<String, Point>,
    /// RMSE of the check points' differences; null without check points.
    #[serde(default)]
    pub check_rmse: Option<Xyz>,
    /// What holds the datum, to which the standard deviations refer.
    #[serde(default)]
    pub datum: Datum,
    /// The CRS of the coordinates, for a project with `crs`; null: the
    /// project's own Cartesian frame.
    #[serde(default)]
    pub frame: Option<Frame>,
    /// The observations.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub observations: Vec<Observation>,
    /// The full covariance (`--full-covariance` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<FullCovariance>,
}
