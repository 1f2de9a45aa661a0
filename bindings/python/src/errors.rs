//! Maps core errors onto the Python exception hierarchy defined in
//! `colinear/errors.py` (ColinearError and its subclasses), with the
//! offending values and indices as attributes.

use colinear_geometry::GeometryError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// Typed handles of the classes of `colinear/errors.py`: a misspelt class
/// does not compile, and the import happens once, when first raised.
pub mod class {
    pyo3::import_exception!(colinear.errors, InputError);
    pyo3::import_exception!(colinear.errors, GeometryError);
    pyo3::import_exception!(colinear.errors, PointBehindCameraError);
    pyo3::import_exception!(colinear.errors, GimbalLockError);
    pyo3::import_exception!(colinear.errors, RayError);
    pyo3::import_exception!(colinear.errors, NotSolvableError);
    pyo3::import_exception!(colinear.errors, NotConvergedError);
    pyo3::import_exception!(colinear.errors, InternalError);
}

/// Builds an exception of class `E` with attributes `attrs`.
pub fn raise<E: pyo3::PyTypeInfo>(py: Python<'_>, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    raise_as(py.get_type::<E>(), message, attrs)
}

/// Builds an exception of the class `cls` with attributes `attrs`.
pub fn raise_as(cls: Bound<'_, PyType>, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let exc = cls.call1((message.clone(),))?;
        for (k, v) in attrs {
            exc.setattr(*k, v)?;
        }
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|e| PyRuntimeError::new_err(format!("{message} (and colinear.errors failed: {e})")))
}

/// The class of a geometry error and its numeric attribute, if any.
fn geometry_class<'py>(py: Python<'py>, e: &GeometryError) -> (Bound<'py, PyType>, Option<(&'static str, f64)>) {
    match e {
        GeometryError::PointBehindCamera { depth } => {
            (py.get_type::<class::PointBehindCameraError>(), Some(("depth", *depth)))
        }
        GeometryError::GimbalLock { cos_middle, .. } => (
            py.get_type::<class::GimbalLockError>(),
            Some(("cos_middle", *cos_middle)),
        ),
        GeometryError::RayParallelToPlane { z } | GeometryError::IntersectionBehindCamera { z } => {
            (py.get_type::<class::RayError>(), Some(("z", *z)))
        }
        GeometryError::DistortionNotInvertible { .. } | GeometryError::DistortionPole { .. } => {
            (py.get_type::<class::GeometryError>(), None)
        }
        GeometryError::NotARotation { .. }
        | GeometryError::InvalidPrincipalDistance { .. }
        | GeometryError::NonFinite { .. }
        | GeometryError::OutOfRange { .. }
        | GeometryError::ZeroQuaternion
        | GeometryError::InvalidPixelSize { .. }
        | GeometryError::UnknownAngleUnit(_)
        | GeometryError::UnknownRotationKind(_)
        | GeometryError::WrongParameterCount { .. }
        | GeometryError::DistortionCount(_) => (py.get_type::<class::InputError>(), None),
    }
}

/// The exception of a geometry error with the message `message` (which
/// names the photo or point) and `index`, the row of a vectorised call.
pub fn geometry_error_as(py: Python<'_>, e: &GeometryError, message: String, index: Option<usize>) -> PyErr {
    let (cls, extra) = geometry_class(py, e);
    let mut attrs: Vec<(&str, Py<PyAny>)> = Vec::new();
    let index_obj = index
        .into_pyobject(py)
        .map(|o| o.unbind())
        .unwrap_or_else(|_| py.None());
    attrs.push(("index", index_obj));
    if let Some((k, v)) = extra {
        let o = v
            .into_pyobject(py)
            .map(|o| o.into_any().unbind())
            .unwrap_or_else(|_| py.None());
        attrs.push((k, o));
    }
    raise_as(cls, message, &attrs)
}

/// The exception for a geometry error of item `index` (None for a scalar call).
pub fn geometry_error(py: Python<'_>, e: &GeometryError, index: Option<usize>) -> PyErr {
    let message = match index {
        Some(i) => format!("item {i}: {e}"),
        None => e.to_string(),
    };
    geometry_error_as(py, e, message, index)
}

/// An input error (bad shape, bad name) with a message.
pub fn input_error(py: Python<'_>, message: String) -> PyErr {
    raise::<class::InputError>(py, message, &[])
}
