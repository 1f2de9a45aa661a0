//! Maps core errors onto the Python exception hierarchy defined in
//! `colinear/errors.py` (ColinearError and its subclasses), with the
//! offending values and indices as attributes.

use colinear_geometry::GeometryError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// Builds an exception of class `name` from `colinear.errors`, with
/// attributes `attrs`.
pub fn raise(py: Python<'_>, name: &str, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("colinear.errors")?.getattr(name)?;
        let exc = cls.call1((message.clone(),))?;
        for (k, v) in attrs {
            exc.setattr(*k, v)?;
        }
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|e| PyRuntimeError::new_err(format!("{message} (and colinear.errors failed: {e})")))
}

/// The exception for a geometry error of item `index` (None for a scalar call).
pub fn geometry_error(py: Python<'_>, e: &GeometryError, index: Option<usize>) -> PyErr {
    let mut attrs: Vec<(&str, Py<PyAny>)> = Vec::new();
    let index_obj = index
        .into_pyobject(py)
        .map(|o| o.unbind())
        .unwrap_or_else(|_| py.None());
    attrs.push(("index", index_obj));
    let (class, extra): (&str, Option<(&str, f64)>) = match e {
        GeometryError::PointBehindCamera { depth } => ("PointBehindCameraError", Some(("depth", *depth))),
        GeometryError::GimbalLock { cos_middle, .. } => ("GimbalLockError", Some(("cos_middle", *cos_middle))),
        GeometryError::RayParallelToPlane { z } | GeometryError::IntersectionBehindCamera { z } => {
            ("RayError", Some(("z", *z)))
        }
        GeometryError::DistortionNotInvertible { .. } => ("GeometryError", None),
        GeometryError::NotARotation { .. } => ("InputError", None),
        GeometryError::InvalidPrincipalDistance { .. }
        | GeometryError::NonFinite { .. }
        | GeometryError::OutOfRange { .. }
        | GeometryError::ZeroQuaternion
        | GeometryError::InvalidPixelSize { .. }
        | GeometryError::UnknownAngleUnit(_)
        | GeometryError::UnknownRotationKind(_)
        | GeometryError::WrongParameterCount { .. } => ("InputError", None),
    };
    if let Some((k, v)) = extra {
        let o = v
            .into_pyobject(py)
            .map(|o| o.into_any().unbind())
            .unwrap_or_else(|_| py.None());
        attrs.push((k, o));
    }
    let message = match index {
        Some(i) => format!("item {i}: {e}"),
        None => e.to_string(),
    };
    raise(py, class, message, &attrs)
}

/// An input error (bad shape, bad name) with a message.
pub fn input_error(py: Python<'_>, message: String) -> PyErr {
    raise(py, "InputError", message, &[])
}
