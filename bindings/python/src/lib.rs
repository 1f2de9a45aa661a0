//! `colinear._native`: the compiled core behind the `colinear` Python
//! package. A thin mirror of the Rust crates, one file per core module;
//! shapes, dtypes and defaults are handled by the Python layer, which passes
//! C-contiguous float64 arrays.
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod block;
mod calibrate;
mod camera;
mod colmap;
mod crs;
mod errors;
mod examples;
mod geometry;
mod rotation;
mod signals;
mod tasks;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    rotation::register(m)?;
    block::register(m)?;
    calibrate::register(m)?;
    camera::register(m)?;
    colmap::register(m)?;
    crs::register(m)?;
    examples::register(m)?;
    geometry::register(m)?;
    tasks::register(m)?;
    Ok(())
}
