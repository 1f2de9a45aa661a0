//! PROJ for the core's CRS path ([`colinear_formats::crs::Proj`]), done by
//! a Python object: `colinear.crs`'s pyproj transformations.

use colinear_formats::crs::{register_proj, CrsDescription, Proj};
use pyo3::prelude::*;

/// The Python object's `local_from_crs`, `crs_from_local` and `describe`.
struct PythonProj(Py<PyAny>);

impl PythonProj {
    fn transform(
        &self,
        method: &str,
        crs: &str,
        origin: [f64; 3],
        points: &[[f64; 3]],
    ) -> Result<Vec<[f64; 3]>, String> {
        Python::attach(|py| {
            let flat: Vec<f64> = points.iter().flatten().copied().collect();
            let out = self
                .0
                .call_method1(py, method, (crs, origin.to_vec(), flat))
                .map_err(|e| e.to_string())?;
            let v: Vec<f64> = out.extract(py).map_err(|e: PyErr| e.to_string())?;
            if v.len() != 3 * points.len() {
                return Err(format!("{method} gave {} numbers for {} points", v.len(), points.len()));
            }
            Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        })
    }
}

impl Proj for PythonProj {
    fn local_from_crs(&self, crs: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String> {
        self.transform("local_from_crs", crs, origin, points)
    }

    fn crs_from_local(&self, crs: &str, origin: [f64; 3], points: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, String> {
        self.transform("crs_from_local", crs, origin, points)
    }

    fn describe(&self, crs: &str, origin: [f64; 3]) -> Result<CrsDescription, String> {
        Python::attach(|py| {
            let out = self
                .0
                .call_method1(py, "describe", (crs, origin.to_vec()))
                .map_err(|e| e.to_string())?;
            let (name, at, geographic): (String, Vec<f64>, bool) = out.extract(py).map_err(|e: PyErr| e.to_string())?;
            match at.as_slice() {
                [lat, lon, h] => Ok(CrsDescription {
                    name,
                    geodetic: [*lat, *lon, *h],
                    geographic,
                }),
                _ => Err(format!("describe gave {} numbers for the origin", at.len())),
            }
        })
    }
}

/// Makes `transformations` the PROJ of every CRS project (once per
/// process; False if one was registered already).
#[pyfunction]
fn register_transformations(transformations: Py<PyAny>) -> bool {
    register_proj(Box::new(PythonProj(transformations)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(register_transformations, m)?)?;
    Ok(())
}
