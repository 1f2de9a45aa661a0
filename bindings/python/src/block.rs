//! Mirror of the adjustment. A `Project` holds the validated core project
//! (cameras, photos, points, observations); Python builds it from its
//! tables (dicts and lists, converted value by value, never through JSON
//! text) or reads it from a file. The verdict and the results come back as
//! Python dicts. Every long call releases the GIL, and the adjustment asks
//! for Ctrl-C between iterations.

use crate::errors::{class, geometry_error_as, raise};
use crate::signals::watching_signals;
use colinear_formats::crs::{adjustment_in_crs, local_project, CrsError};
use colinear_formats::line_scanner_results::line_scanner_results_model;
use colinear_formats::project::any_project_from_value;
use colinear_formats::project_json::project_json;
use colinear_formats::results::{check_model, results_model, Layout};
use colinear_formats::FormatError;
use colinear_formats::{read_any_project, AnyProject, LineScannerProject};
use colinear_lsq::{Interrupt, LinearSolver, LsqError, Options};
use colinear_photogrammetry::adjust::{
    adjust, check_with_rank, AdjustError, AdjustedRotation, AdjustmentSettings, CheckReport, Severity,
};
use colinear_photogrammetry::line_scanner::{adjust_line_scanner, check_line_scanner, LineScannerAdjustError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// An input error; `entry`, `id` and `field` name the user's object where
/// the error has one.
fn input(py: Python<'_>, e: FormatError) -> PyErr {
    let mut attrs: Vec<(&str, Py<PyAny>)> = Vec::new();
    let mut named = |entry: &str, id: &str, field: Option<&str>| {
        for (k, v) in [("entry", Some(entry)), ("id", Some(id)), ("field", field)] {
            if let Some(Ok(o)) = v.map(|v| v.into_pyobject(py)) {
                attrs.push((k, o.into_any().unbind()));
            }
        }
    };
    match &e {
        FormatError::InvalidValue { entry, id, field, .. } => named(entry, id, Some(field)),
        FormatError::Geometry { entry, id, .. } | FormatError::Duplicate { entry, id, .. } => named(entry, id, None),
        _ => {}
    }
    raise::<class::InputError>(py, e.to_string(), &attrs)
}

/// A Python value as a value of the project tree, `at` naming it in errors
/// (`photo[2].approx.omega`). None is left out by the caller; numpy scalars
/// convert through `float`/`int`.
fn to_value(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    let py = v.py();
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| raise::<class::InputError>(py, format!("{at}: integer {v} is out of range"), &[]));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| raise::<class::InputError>(py, format!("{at}: key {k} is not a string"), &[]))?;
            if !x.is_none() {
                let value = to_value(&x, &format!("{at}.{key}"))?;
                t.insert(key, value);
            }
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v
            .try_iter()?
            .enumerate()
            .map(|(i, x)| to_value(&x?, &format!("{at}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and other numbers: integers first (numpy.int64 has
    // __index__), then floats.
    if v.hasattr("__index__")? {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    let type_name = v.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    Err(raise::<class::InputError>(
        py,
        format!("{at}: a {type_name} is not a number, text, list or mapping"),
        &[],
    ))
}

/// A results or verdict JSON value as Python objects.
fn to_python(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        Value::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any().unbind(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        Value::Array(a) => {
            let mut items = Vec::with_capacity(a.len());
            for (i, x) in a.iter().enumerate() {
                // Results of a large block are millions of values: Ctrl-C
                // is honoured while they are converted too.
                if i % 4096 == 4095 {
                    py.check_signals()?;
                }
                items.push(to_python(py, x)?);
            }
            PyList::new(py, items)?.into_any().unbind()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_python(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// A typed value of the results model (colinear-results) as Python dicts
/// and lists, field for field as the results file has them.
pub(crate) fn model_to_python<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<Py<PyAny>> {
    pythonize::pythonize(py, v)
        .map(Bound::unbind)
        .map_err(|e| raise::<class::InputError>(py, format!("results: {e}"), &[]))
}

fn settings(
    py: Python<'_>,
    p: &colinear_formats::Project,
    max_iterations: usize,
    solver: &str,
    full_covariance: bool,
) -> PyResult<AdjustmentSettings> {
    let linear_solver = match solver {
        "auto" => LinearSolver::Auto,
        "dense-schur" => LinearSolver::DenseSchur,
        "sparse-schur" => LinearSolver::SparseSchur,
        "dense-normal" => LinearSolver::DenseNormal,
        other => {
            return Err(raise::<class::InputError>(
                py,
                format!("solver {other:?} is not auto, dense-schur, sparse-schur or dense-normal"),
                &[],
            ))
        }
    };
    let rotation = AdjustedRotation::try_from(p.settings.rotation)
        .map_err(|e| raise::<class::NotSolvableError>(py, format!("not solvable: {e}"), &[]))?;
    Ok(AdjustmentSettings {
        rotation,
        photo_sigma: p.settings.photo_sigma,
        residual_frame: p.settings.residual_frame,
        options: Options {
            max_iterations,
            linear_solver,
            ..Options::default()
        },
        full_covariance,
        ..AdjustmentSettings::default()
    })
}

/// `NotSolvableError` of a check's verdict, its errors as `findings`.
fn not_solvable(py: Python<'_>, report: &CheckReport) -> PyErr {
    let findings: Vec<String> = report
        .findings
        .iter()
        .filter(|f| f.severity() == Severity::Error)
        .map(|f| f.to_string())
        .collect();
    let attrs: Vec<(&str, Py<PyAny>)> = match findings.into_pyobject(py) {
        Ok(o) => vec![("findings", o.into_any().unbind())],
        Err(_) => Vec::new(),
    };
    raise::<class::NotSolvableError>(py, format!("not solvable: {}", report.errors_in_words()), &attrs)
}

fn adjust_error(py: Python<'_>, e: AdjustError) -> PyErr {
    match &e {
        AdjustError::NotSolvable(report) => not_solvable(py, report),
        AdjustError::NoApproximation { .. } => raise::<class::NotSolvableError>(py, e.to_string(), &[]),
        AdjustError::NoPhotoSigma { .. }
        | AdjustError::BadCovariance { .. }
        | AdjustError::PartlyFixedQuaternion(_)
        | AdjustError::Tie { .. } => raise::<class::InputError>(py, e.to_string(), &[]),
        AdjustError::Geometry { source, .. } => geometry_error_as(py, source, e.to_string(), None),
        AdjustError::TiePoint { .. } => raise::<class::GeometryError>(py, e.to_string(), &[]),
        AdjustError::Block(_) => raise::<class::InternalError>(py, e.to_string(), &[]),
        AdjustError::Engine(engine) => match engine {
            LsqError::RankDeficient { .. } | LsqError::EliminatedBlockSingular { .. } => {
                raise::<class::NotSolvableError>(py, e.to_string(), &[])
            }
            LsqError::Evaluation { .. } | LsqError::Preparation { .. } | LsqError::NonFiniteCost { .. } => {
                raise::<class::NotConvergedError>(py, e.to_string(), &[])
            }
            LsqError::TooLargeForDense { .. } => raise::<class::InputError>(py, e.to_string(), &[]),
            LsqError::TwoEliminatedBlocks { .. }
            | LsqError::LinearAlgebra { .. }
            | LsqError::UnknownBlock { .. }
            | LsqError::EliminatedBlockSizes { .. }
            | LsqError::TooLarge => raise::<class::InternalError>(py, e.to_string(), &[]),
        },
    }
}

/// A CRS project's failure: its CRS, PROJ's message or the photo or point.
fn crs_error(py: Python<'_>, e: CrsError) -> PyErr {
    raise::<class::InputError>(py, e.to_string(), &[])
}

/// A validated project: the core's image block and its settings, or a
/// line scanner's block (`line_scanner`; then `inner` is an empty frame
/// project the frame methods refuse).
#[pyclass(module = "colinear._native", name = "Project", frozen)]
pub struct PyProject {
    inner: Arc<colinear_formats::Project>,
    line_scanner: Option<Arc<LineScannerProject>>,
    /// The files it was read from (none for tables built in memory): what
    /// its results' writers must not replace.
    sources: Vec<String>,
}

fn from_any(p: AnyProject) -> PyProject {
    match p {
        AnyProject::Frames(p) => PyProject {
            inner: Arc::new(*p),
            line_scanner: None,
            sources: Vec::new(),
        },
        AnyProject::LineScanner(ls) => PyProject {
            inner: Arc::new(colinear_formats::Project {
                path: ls.path.clone(),
                settings: ls.settings.clone(),
                block: colinear_photogrammetry::ImageBlock::new(),
                frame: None,
            }),
            line_scanner: Some(Arc::new(ls)),
            sources: Vec::new(),
        },
    }
}

fn line_scanner_error(py: Python<'_>, e: LineScannerAdjustError) -> PyErr {
    match &e {
        LineScannerAdjustError::NotSolvable(report) => not_solvable(py, report),
        LineScannerAdjustError::TiePoint { .. } => raise::<class::NotSolvableError>(py, e.to_string(), &[]),
        LineScannerAdjustError::RankDefect { .. } => raise::<class::NotSolvableError>(py, e.to_string(), &[]),
        LineScannerAdjustError::Engine(_) | LineScannerAdjustError::Quaternion { .. } => {
            raise::<class::NotConvergedError>(py, e.to_string(), &[])
        }
        LineScannerAdjustError::Geometry(_) => raise::<class::GeometryError>(py, e.to_string(), &[]),
        LineScannerAdjustError::Observation { .. }
        | LineScannerAdjustError::Priors { .. }
        | LineScannerAdjustError::DuplicatePoint(_) => raise::<class::InputError>(py, e.to_string(), &[]),
    }
}

impl PyProject {
    /// The project in the local frame of its CRS, or itself. PROJ (pyproj)
    /// runs on this, the caller's thread: its contexts belong to Python's
    /// threads, and the adjustment's worker is not one.
    fn local(&self, py: Python<'_>) -> PyResult<Arc<colinear_formats::Project>> {
        let p = Arc::clone(&self.inner);
        match py.detach(|| local_project(&p)) {
            Ok(Some(local)) => Ok(Arc::new(local)),
            Ok(None) => Ok(p),
            Err(e) => Err(crs_error(py, e)),
        }
    }
}

#[pymethods]
impl PyProject {
    /// Reads a project file (.toml or .json, with its CSV files).
    #[staticmethod]
    fn load(py: Python<'_>, path: &str) -> PyResult<Self> {
        // The error is boxed to cross the GIL boundary cheaply.
        let (p, sources) =
            py.detach(|| colinear_formats::recording(|| read_any_project(Path::new(path), &|_| ()).map_err(Box::new)));
        let mut project = from_any(p.map_err(|e| input(py, *e))?);
        project.sources = sources
            .into_iter()
            .map(|f| f.path.to_string_lossy().into_owned())
            .collect();
        Ok(project)
    }

    /// The files the project was read from: the project file, its tables
    /// and camera files (empty for a block built from tables).
    fn sources(&self) -> Vec<String> {
        self.sources.clone()
    }

    /// Validates the project's tables (the project file's structure as
    /// dicts and lists); errors name the entry and its id.
    #[staticmethod]
    fn from_tables(py: Python<'_>, tables: &Bound<'_, PyDict>) -> PyResult<Self> {
        let value = to_value(tables.as_any(), "project")?;
        let dir = std::env::current_dir().unwrap_or_default();
        let p = py
            .detach(|| any_project_from_value(value, &dir).map_err(Box::new))
            .map_err(|e| input(py, *e))?;
        Ok(from_any(p))
    }

    /// `frames` or `line_scanner`.
    #[getter]
    fn kind(&self) -> &'static str {
        if self.line_scanner.is_some() {
            "line_scanner"
        } else {
            "frames"
        }
    }

    /// The project's tables, canonical (observations inline).
    fn tables(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(ls) = &self.line_scanner {
            return Err(raise::<class::InputError>(
                py,
                format!(
                    "{}: a line scanner project's tables are its files (trajectories, observations): \
                     Block.project and pickling are not offered for it; load it from its file",
                    ls.path.display()
                ),
                &[],
            ));
        }
        let tables = project_json(&self.inner.block, &self.inner.settings).map_err(|e| input(py, e))?;
        to_python(py, &tables)
    }

    /// Cameras, photos, points and observations: their counts (a line
    /// scanner's: its camera, strips, points, observations).
    fn counts(&self) -> (usize, usize, usize, usize) {
        if let Some(ls) = &self.line_scanner {
            let b = &ls.block;
            return (1, b.strips.len(), b.points.len(), b.observations.len());
        }
        let b = &self.inner.block;
        (
            b.cameras().len(),
            b.photos().len(),
            b.points().len(),
            b.observations().len(),
        )
    }

    /// The unit of every angle in and out.
    #[getter]
    fn angle_unit(&self) -> &'static str {
        self.inner.settings.angle_unit.name()
    }

    /// The verdict before solving. Ctrl-C interrupts it.
    fn check(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(ls) = &self.line_scanner {
            let ls = Arc::clone(ls);
            let r = py.detach(move || check_model(&check_line_scanner(&ls.block)));
            return model_to_python(py, &r);
        }
        let st = settings(py, &self.inner, 50, "auto", false)?;
        let p = self.local(py)?;
        let r = watching_signals(py, None, move || {
            check_with_rank(&p.block, &st).map(|r| check_model(&r))
        })?;
        model_to_python(py, &r.map_err(|e| adjust_error(py, e))?)
    }

    /// Adjusts; the results (also when the iteration did not converge:
    /// then without estimates). Ctrl-C raises KeyboardInterrupt at once and
    /// stops the adjustment at its next iteration or phase.
    #[pyo3(signature = (max_iterations=50, solver="auto", full_covariance=false))]
    fn adjust(
        &self,
        py: Python<'_>,
        max_iterations: usize,
        solver: &str,
        full_covariance: bool,
    ) -> PyResult<Py<PyAny>> {
        if let Some(ls) = &self.line_scanner {
            return self.adjust_line_scanner(py, ls, max_iterations, solver, full_covariance);
        }
        let mut st = settings(py, &self.inner, max_iterations, solver, full_covariance)?;
        let stop = Arc::new(AtomicBool::new(false));
        let asked = Arc::clone(&stop);
        st.options.interrupt = Some(Interrupt(Arc::new(move || asked.load(Ordering::Relaxed))));
        // A project in a CRS adjusts in its local frame, and its results
        // go back into the CRS (docs/formats.md).
        let p = self.local(py)?;
        let q = Arc::clone(&p);
        let a = watching_signals(py, Some(stop), move || adjust(&q.block, &st))?;
        let mut a = a.map_err(|e| adjust_error(py, e))?;
        let r = py.detach(|| match adjustment_in_crs(&p, &mut a) {
            // A run that did not converge reports no values: where PROJ
            // refuses its last iterate, its status is the answer.
            Err(e) if a.converged() => Err(e),
            _ => Ok(results_model(&p, &a, Layout::Inline)),
        });
        model_to_python(py, &r.map_err(|e| crs_error(py, e))?)
    }

    fn __repr__(&self) -> String {
        let (c, ph, pt, o) = self.counts();
        if self.line_scanner.is_some() {
            return format!("Project(line scanner: {ph} strips, {pt} points, {o} observations)");
        }
        format!("Project({c} cameras, {ph} photos, {pt} points, {o} observations)")
    }
}

impl PyProject {
    /// A line scanner's adjustment: the results model (`strips` holds the
    /// fixes). Ctrl-C as for frames.
    fn adjust_line_scanner(
        &self,
        py: Python<'_>,
        ls: &Arc<LineScannerProject>,
        max_iterations: usize,
        solver: &str,
        full_covariance: bool,
    ) -> PyResult<Py<PyAny>> {
        if full_covariance {
            return Err(raise::<class::InputError>(
                py,
                "full_covariance is not offered for line scanner blocks yet".to_string(),
                &[],
            ));
        }
        let mut options = settings(py, &self.inner, max_iterations, solver, false)?.options;
        let stop = Arc::new(AtomicBool::new(false));
        let asked = Arc::clone(&stop);
        options.interrupt = Some(Interrupt(Arc::new(move || asked.load(Ordering::Relaxed))));
        let p = Arc::clone(ls);
        let a = watching_signals(py, Some(stop), move || {
            adjust_line_scanner(&p.block, &options).map(|a| line_scanner_results_model(&p, &a))
        })?;
        model_to_python(py, &a.map_err(|e| line_scanner_error(py, e))?)
    }
}

/// The HTML report of a results dict (as `Block.adjust` returns it).
#[pyfunction]
fn report_html(py: Python<'_>, results: &Bound<'_, PyDict>, title: &str) -> PyResult<String> {
    let r: colinear_results::Results = pythonize::depythonize(results.as_any())
        .map_err(|e| raise::<class::InputError>(py, format!("results: {e}"), &[]))?;
    Ok(colinear_report::html_report(&r, title))
}

/// A results dict checked field by field against the results model (the
/// schema of docs/results.schema.json) and returned as the model writes it;
/// an InputError names the field that does not fit.
#[pyfunction]
fn results_checked(py: Python<'_>, results: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let schema = results
        .cast::<PyDict>()
        .ok()
        .and_then(|d| d.get_item("schema").ok().flatten())
        .and_then(|s| s.extract::<String>().ok());
    if schema.as_deref() != Some(colinear_results::SCHEMA) {
        let found = schema.map_or("no schema".to_string(), |s| format!("schema {s:?}"));
        return Err(raise::<class::InputError>(py,
            format!(
                "not colinear results of schema {} ({found}): a Result comes from Block.adjust or a results file of this colinear",
                colinear_results::SCHEMA
            ),
            &[],
        ));
    }
    let r: colinear_results::Results =
        pythonize::depythonize(results).map_err(|e| raise::<class::InputError>(py, format!("results: {e}"), &[]))?;
    model_to_python(py, &r)
}

/// Writes `text` to `path` atomically (temporary file and rename).
/// Writes `text` to `path` under colinear's output policy
/// (docs/reliability.md): never onto one of `inputs` (the files the
/// results came from), never onto a file colinear did not write unless
/// `force`; atomically, or as a stream to a device.
#[pyfunction]
fn write_output(py: Python<'_>, path: &str, text: &str, inputs: Vec<String>, force: bool) -> PyResult<()> {
    let inputs = inputs
        .iter()
        .filter_map(|p| colinear_formats::InputFile::of(Path::new(p)))
        .collect();
    colinear_formats::Outputs::new(inputs, force)
        .write(Path::new(path), text.as_bytes())
        .map_err(|e| input(py, e))
}

#[pyfunction]
fn run_cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| colinear_cli::run(argv))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProject>()?;
    m.add_function(wrap_pyfunction!(report_html, m)?)?;
    m.add_function(wrap_pyfunction!(results_checked, m)?)?;
    m.add("RESULTS_SCHEMA", colinear_results::SCHEMA)?;
    m.add_function(wrap_pyfunction!(write_output, m)?)?;
    m.add_function(wrap_pyfunction!(run_cli, m)?)?;
    Ok(())
}
