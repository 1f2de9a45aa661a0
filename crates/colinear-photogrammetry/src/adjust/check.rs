//! The verdict before solving: the chapter's count of equations against
//! unknowns, and the structural defects that make a block unsolvable.

use super::AdjustedRotation;
use crate::{ImageBlock, OrientationState, PhotoId, PointId, PointRole, Treatment};
use colinear_lsq::Verdict;
use std::fmt;

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// The block cannot be solved as it stands.
    Error,
    /// The block can be solved, but something deserves a look.
    Warning,
}

/// Something the check found, with the ids involved.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// More unknowns than equations.
    TooFewEquations {
        /// n.
        equations: usize,
        /// u − conditions.
        unknowns: usize,
    },
    /// Redundancy zero: a solution exists but nothing checks it.
    NotControllable,
    /// No image observations at all: nothing to adjust.
    EmptyBlock,
    /// A tie or check point measured in fewer than two photos cannot be
    /// intersected.
    PointInFewerThanTwoPhotos {
        /// The point.
        point: PointId,
        /// How many photos see it.
        photos: usize,
    },
    /// A line scanner's tie or check point on fewer than two rays cannot
    /// be intersected.
    PointOnFewerThanTwoRays {
        /// The point.
        point: PointId,
        /// How many image lines see it.
        rays: usize,
    },
    /// A line scanner's orientation fix whose centre no observation's
    /// interpolation window and no GNSS prior reaches, or whose attitude no
    /// observation's and no IMU prior: undetermined.
    FixUndetermined {
        /// The strip.
        strip: String,
        /// The fix's index in its strip.
        fix: usize,
        /// Its time (seconds).
        time: f64,
        /// `centre`, `attitude`, or `centre and attitude`.
        part: &'static str,
    },
    /// A point no photo measures; it is left out.
    PointNotObserved {
        /// The point.
        point: PointId,
    },
    /// A photo with orientation unknowns measures fewer than 3 points.
    PhotoWithTooFewPoints {
        /// The photo.
        photo: PhotoId,
        /// How many points it measures.
        points: usize,
    },
    /// A photo with no measurements; it is left out.
    PhotoNotObserved {
        /// The photo.
        photo: PhotoId,
    },
    /// A photo without approximate orientation.
    MissingApproximation {
        /// The photo.
        photo: PhotoId,
    },
    /// Nothing fixes the block in object space: no control point, no photo
    /// of known orientation, no orientation prior.
    NoDatum,
    /// After the adjustment: two unknowns, one of them of the interior
    /// orientation, correlated above 0.95 (`adjust/correlations.rs`).
    HighCorrelation {
        /// The first (`camera k c`).
        first: String,
        /// The second (`Z0 of photo 101`: the photo of the largest |ρ|).
        second: String,
        /// The correlation coefficient.
        rho: f64,
        /// How many photos exceed the threshold (0: within the camera).
        photos: usize,
    },
    /// The approximate orientations given could not be used (a tie point
    /// behind a photo, no convergence): colinear computed its own and
    /// adjusted from those.
    ApproximationsReplaced {
        /// How many photos had approximations.
        photos: usize,
        /// What went wrong with them.
        why: String,
    },
    /// The chapter's warning: the points a camera with interior unknowns
    /// sees lie on a plane, and every photo looks at it squarely: c, x0, y0
    /// are not determinable (`adjust/flat_field.rs`).
    FlatObjectField {
        /// The camera.
        camera: crate::CameraId,
        /// Rms distance of its points from their plane (object units).
        relief: f64,
        /// Largest distance of a projection centre from the plane.
        distance: f64,
        /// Largest angle of an optical axis to the plane's normal (rad).
        tilt: f64,
    },
    /// No approximate orientations could be computed (or used) for the
    /// check's factorisation; the reason.
    NoApproximations {
        /// Why, in the adjustment's words.
        why: String,
    },
    /// After factorisation: unknowns the observations cannot separate.
    RankDefect {
        /// The parameters involved, named (`photo 12 kappa`), largest share first.
        parameters: Vec<String>,
        /// The photogrammetric reading of the defect.
        explanation: String,
    },
}

impl Finding {
    /// Error or warning.
    pub fn severity(&self) -> Severity {
        match self {
            Finding::NotControllable
            | Finding::PointNotObserved { .. }
            | Finding::PhotoNotObserved { .. }
            | Finding::MissingApproximation { .. }
            | Finding::HighCorrelation { .. }
            | Finding::ApproximationsReplaced { .. } => Severity::Warning,
            _ => Severity::Error,
        }
    }

    /// A stable machine-readable code.
    pub fn code(&self) -> &'static str {
        match self {
            Finding::TooFewEquations { .. } => "too_few_equations",
            Finding::NotControllable => "not_controllable",
            Finding::EmptyBlock => "empty_block",
            Finding::PointInFewerThanTwoPhotos { .. } => "point_in_fewer_than_two_photos",
            Finding::PointOnFewerThanTwoRays { .. } => "point_on_fewer_than_two_rays",
            Finding::FixUndetermined { .. } => "fix_undetermined",
            Finding::PointNotObserved { .. } => "point_not_observed",
            Finding::PhotoWithTooFewPoints { .. } => "photo_with_too_few_points",
            Finding::PhotoNotObserved { .. } => "photo_not_observed",
            Finding::MissingApproximation { .. } => "missing_approximation",
            Finding::NoDatum => "no_datum",
            Finding::HighCorrelation { .. } => "high_correlation",
            Finding::ApproximationsReplaced { .. } => "approximations_replaced",
            Finding::FlatObjectField { .. } => "flat_object_field",
            Finding::NoApproximations { .. } => "no_approximations",
            Finding::RankDefect { .. } => "rank_defect",
        }
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Finding::TooFewEquations { equations, unknowns } => {
                write!(f, "too few equations: {equations} for {unknowns} unknowns")
            }
            Finding::NotControllable => {
                write!(f, "solvable but not controllable: redundancy 0, sigma0 and residuals cannot be checked")
            }
            Finding::EmptyBlock => write!(f, "empty block: the project has no image observations"),
            Finding::PointInFewerThanTwoPhotos { point, photos } => {
                write!(f, "point {point} is measured in {photos} photo(s): it cannot be intersected")
            }
            Finding::PointOnFewerThanTwoRays { point, rays } => {
                write!(f, "point {point} is seen by {rays} image line(s): it cannot be intersected")
            }
            Finding::FixUndetermined { strip, fix, time, part } => write!(
                f,
                "strip {strip}, fix {fix} (t = {time:?} s): its {part} undetermined: no observation between its \
                 neighbouring fixes{} reaches it; give priors, or a longer fix spacing",
                match *part {
                    "centre" => " and no GNSS prior",
                    "attitude" => " and no IMU prior",
                    _ => ", no GNSS and no IMU prior",
                }
            ),
            Finding::PointNotObserved { point } => write!(f, "point {point} is measured in no photo: left out"),
            Finding::PhotoWithTooFewPoints { photo, points } => write!(
                f,
                "photo {photo} measures {points} point(s): its exterior orientation (6 unknowns) needs at least 3"
            ),
            Finding::PhotoNotObserved { photo } => write!(f, "photo {photo} has no measurements: left out"),
            Finding::MissingApproximation { photo } => write!(
                f,
                "photo {photo} has no approximate orientation: it is computed from the control (resection) and intersected points"
            ),
            Finding::HighCorrelation {
                first,
                second,
                rho,
                photos,
            } => {
                write!(f, "{first} and {second} correlate at {rho:.3}: the adjustment hardly separates them")?;
                if *photos > 1 {
                    write!(f, " ({photos} photos above 0.95)")?;
                }
                Ok(())
            }
            Finding::ApproximationsReplaced { photos, why } => write!(
                f,
                "the approximate orientations given for {photos} photo(s) could not be used ({why}): \
                 colinear computed its own and adjusted from them (check the given values and their angle unit)"
            ),
            Finding::FlatObjectField {
                camera,
                relief,
                distance,
                tilt,
            } => write!(
                f,
                "object points coplanar: interior orientation not determinable (camera {camera}: its points lie \
                 within {relief:.3} of a plane seen from {distance:.1} away, every optical axis within {:.1}° of \
                 its normal; fix c, x0, y0, or add relief or convergent photos)",
                tilt.to_degrees()
            ),
            Finding::NoApproximations { why } => write!(f, "no approximate orientations: {why}"),
            Finding::NoDatum => write!(
                f,
                "no datum: no control point, no photo of known orientation and no orientation prior fix the block in object space"
            ),
            Finding::RankDefect { parameters, explanation } => {
                write!(f, "{explanation} (involved: {})", parameters.join(", "))
            }
        }
    }
}

/// How many errors [`CheckReport::errors_in_words`] names.
pub const ERRORS_IN_WORDS: usize = 5;

/// The result of the check.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// not solvable / solvable but not controllable / controllable.
    pub verdict: Verdict,
    /// n: observation equations (2 per measured photo point, 3 per weighted
    /// control point, one per prior component).
    pub equations: usize,
    /// u: unknowns (a free quaternion counts 4).
    pub unknowns: usize,
    /// Conditions between the unknowns (1 per free quaternion).
    pub conditions: usize,
    /// r = n − u + conditions.
    pub redundancy: i64,
    /// What the check found.
    pub findings: Vec<Finding>,
}

impl CheckReport {
    /// The errors among the findings in one line: the first
    /// [`ERRORS_IN_WORDS`] of them, and how many more (a block with
    /// thousands of single-ray points says so in a line, not a page).
    pub fn errors_in_words(&self) -> String {
        let errors: Vec<String> = self
            .findings
            .iter()
            .filter(|f| f.severity() == Severity::Error)
            .map(|f| f.to_string())
            .collect();
        let mut s = errors[..errors.len().min(ERRORS_IN_WORDS)].join("; ");
        if errors.len() > ERRORS_IN_WORDS {
            s.push_str(&format!("; and {} more errors", errors.len() - ERRORS_IN_WORDS));
        }
        s
    }

    /// Recomputes the verdict from counts and findings.
    pub(crate) fn settle(&mut self) {
        let dof = self.unknowns - self.conditions;
        let by_counts = Verdict::from_counts(self.equations, dof);
        if by_counts == Verdict::NotSolvable
            && !self
                .findings
                .iter()
                .any(|f| matches!(f, Finding::TooFewEquations { .. }))
        {
            self.findings.insert(
                0,
                Finding::TooFewEquations {
                    equations: self.equations,
                    unknowns: dof,
                },
            );
        }
        let error = self.findings.iter().any(|f| f.severity() == Severity::Error);
        // One verdict: a block that cannot be solved is not also "solvable
        // but not controllable" (an empty block has 0 equations for 0
        // unknowns; a rank defect found after the counts said r = 0).
        if error {
            self.findings.retain(|f| f != &Finding::NotControllable);
        } else if by_counts == Verdict::SolvableNotControllable && !self.findings.contains(&Finding::NotControllable) {
            self.findings.push(Finding::NotControllable);
        }
        self.verdict = if error { Verdict::NotSolvable } else { by_counts };
    }
}

/// Which photos and points take part, and how many rays each has.
pub(crate) struct Participation {
    /// Per point: number of photos measuring it.
    pub point_rays: Vec<usize>,
    /// Per photo: number of points it measures.
    pub photo_points: Vec<usize>,
    /// Per photo: the index of its camera.
    pub photo_camera: Vec<Option<usize>>,
    /// Per camera: whether a photo that takes part uses it.
    pub camera_used: Vec<bool>,
}

pub(crate) fn participation(block: &ImageBlock) -> Participation {
    let mut point_rays = vec![0; block.points().len()];
    let mut photo_points = vec![0; block.photos().len()];
    for &(photo, point) in block.observation_links() {
        point_rays[point] += 1;
        photo_points[photo] += 1;
    }
    // One pass over the photos: a camera per photo is common in large blocks.
    let photo_camera: Vec<Option<usize>> = block.photos().iter().map(|p| block.camera_index(&p.camera)).collect();
    let mut camera_used = vec![false; block.cameras().len()];
    for (&c, &n) in photo_camera.iter().zip(&photo_points) {
        if let (Some(c), true) = (c, n > 0) {
            camera_used[c] = true;
        }
    }
    Participation {
        point_rays,
        photo_points,
        photo_camera,
        camera_used,
    }
}

/// Does the photo's orientation contain unknowns?
pub(crate) fn photo_has_unknowns(photo: &crate::Photo, kind: AdjustedRotation) -> bool {
    match photo.orientation {
        Some(OrientationState::Known(_)) => false,
        _ => photo.fixed.len() < 3 + kind.len(),
    }
}

/// The verdict before solving: counts and structural findings.
pub fn check(block: &ImageBlock, kind: AdjustedRotation) -> CheckReport {
    let part = participation(block);
    let mut findings = Vec::new();
    if block.observations().is_empty() {
        findings.push(Finding::EmptyBlock);
    }
    let mut equations = 0;
    let mut unknowns = 0;
    let mut conditions = 0;
    let mut datum = false;
    let points = count_points(block.points(), &part.point_rays, &mut findings, |point, photos| {
        Finding::PointInFewerThanTwoPhotos { point, photos }
    });
    equations += points.equations;
    unknowns += points.unknowns;
    datum |= points.datum;
    equations += 2 * block.observations().len();
    for (i, ph) in block.photos().iter().enumerate() {
        if part.photo_points[i] == 0 {
            findings.push(Finding::PhotoNotObserved { photo: ph.id.clone() });
            continue;
        }
        if ph.orientation.is_none() {
            findings.push(Finding::MissingApproximation { photo: ph.id.clone() });
        }
        if matches!(ph.orientation, Some(OrientationState::Known(_))) {
            datum = true;
            continue;
        }
        let n = 3 + kind.len();
        let fixed_rotation = kind
            .param_names()
            .iter()
            .filter(|c| ph.fixed.iter().any(|f| f == *c))
            .count();
        let fixed = ph.fixed.len();
        unknowns += n - fixed;
        if kind == AdjustedRotation::Quaternion && fixed_rotation == 0 {
            conditions += 1;
        }
        if fixed > 0 {
            datum = true;
        }
        if let Some(prior) = &ph.prior {
            if let Some(_c) = prior.centre {
                equations += 3;
                datum = true;
            }
            if prior.angles.is_some() {
                equations += 3;
            }
        }
        if photo_has_unknowns(ph, kind) && part.photo_points[i] < 3 {
            findings.push(Finding::PhotoWithTooFewPoints {
                photo: ph.id.clone(),
                points: part.photo_points[i],
            });
        }
    }
    for (cam, &used) in block.cameras().iter().zip(&part.camera_used) {
        if !used {
            continue;
        }
        for t in &cam.treatment {
            match t {
                Treatment::Fixed | Treatment::Tied { .. } => {}
                Treatment::Free => unknowns += 1,
                Treatment::Observed { .. } => {
                    unknowns += 1;
                    equations += 1;
                }
            }
        }
    }
    if !datum && !block.observations().is_empty() {
        findings.push(Finding::NoDatum);
    }
    let mut report = CheckReport {
        verdict: Verdict::NotSolvable,
        equations,
        unknowns,
        conditions,
        redundancy: equations as i64 - unknowns as i64 + conditions as i64,
        findings,
    };
    report.settle();
    report
}

/// What the object points add to a check's counts.
pub(crate) struct PointCounts {
    /// 3 per weighted control point.
    pub equations: usize,
    /// 3 per point not held fixed.
    pub unknowns: usize,
    /// Whether a control point fixes the datum.
    pub datum: bool,
}

/// The chapter's counts of the points seen by `rays[i]` rays each, for
/// frames and line scanners alike: a point no ray sees is left out (and
/// named), a tie or check point on one ray is named by `few`.
pub(crate) fn count_points(
    points: &[crate::ObjectPoint],
    rays: &[usize],
    findings: &mut Vec<Finding>,
    few: impl Fn(PointId, usize) -> Finding,
) -> PointCounts {
    let mut c = PointCounts {
        equations: 0,
        unknowns: 0,
        datum: false,
    };
    for (p, &n) in points.iter().zip(rays) {
        if n == 0 {
            findings.push(Finding::PointNotObserved { point: p.id.clone() });
            continue;
        }
        match (p.role, p.sigma) {
            (PointRole::Control, None) => c.datum = true,
            (PointRole::Control, Some(_)) => {
                c.datum = true;
                c.equations += 3;
                c.unknowns += 3;
            }
            _ => {
                c.unknowns += 3;
                if n < 2 {
                    findings.push(few(p.id.clone(), n));
                }
            }
        }
    }
    c
}
