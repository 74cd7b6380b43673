//! Errors at the boundary: the core's `CoreError` and any panic become instances of the Python
//! classes in `quadctl.errors`, so Python code catches them like any other exception.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;
use quadctl_core::CoreError;

static PARAMETER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn class(
    py: Python<'_>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
) -> PyResult<Py<PyType>> {
    cell.get_or_try_init(py, || {
        let module = py.import("quadctl.errors")?;
        Ok::<_, PyErr>(module.getattr(name)?.cast_into::<PyType>()?.unbind())
    })
    .map(|t| t.clone_ref(py))
}

/// A `quadctl.errors.ParameterError` (a `ValueError`) with `message`.
pub fn parameter_error(message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match class(py, &PARAMETER_ERROR, "ParameterError") {
        Ok(cls) => PyErr::from_type(cls.into_bound(py), message),
        Err(e) => e,
    })
}

/// A `quadctl.errors.InternalError`: a bug inside the core, reported instead of aborting.
pub fn internal_error(message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match class(py, &INTERNAL_ERROR, "InternalError") {
        Ok(cls) => PyErr::from_type(cls.into_bound(py), message),
        Err(_) => PyRuntimeError::new_err(message),
    })
}

/// A `ParameterError` with `message` whose `field` attribute is `field` (the dotted name the
/// message starts with), so that a caller can say where in its own input the value came from.
pub fn field_error(field: &str, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let made = class(py, &PARAMETER_ERROR, "ParameterError")
            .and_then(|cls| cls.bind(py).call1((message, field)));
        match made {
            Ok(exc) => PyErr::from_value(exc),
            Err(e) => e,
        }
    })
}

/// The core's validation error, as a `ParameterError` naming the field.
pub fn core_error(e: CoreError) -> PyErr {
    field_error(e.field(), e.to_string())
}

/// The core's error about a name that is none of those it lists (`CoreError::UnknownName`),
/// with the name it was given: `vehicle must be one of paper, ..., got 'blimp'`.
pub fn name_error(e: CoreError, given: &str) -> PyErr {
    field_error(e.field(), format!("{e}, got '{given}'"))
}

/// Run `f`, turning a panic into an error value so that it never unwinds into Python.
pub fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let detail = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        format!("internal error in {what}: {detail}")
    })
}
