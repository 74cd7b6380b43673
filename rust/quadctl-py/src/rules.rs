//! The core's rules for Python: the constants that Python reads instead of repeating them
//! (controller names, flag bits, layouts, the flight envelope, limits, bytes per recorded
//! sample) and the check of a whole flight configuration.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyModule, PyTuple};
use quadctl_core::closed_loop::{ENVELOPE, MAX_STEPS, MAX_SUBSTEPS};
use quadctl_core::controller::{NetworkInputs, FLAGS};
use quadctl_core::mixer::Layout;
use quadctl_core::recording::TrajectoryRecorder;
use quadctl_core::trajectory::MAX_SEGMENTS;

use crate::convert;

/// Check a flight configuration dict (what `quadctl._bridge.flight_config` builds) as the core
/// checks every flight (`Flight::validate`): `None`, or a `ParameterError` whose `field` names
/// the value (e.g. `"initial_state.phi"`, `"actuators.motor_tau"`).
#[pyfunction]
pub fn validate_flight(flight: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::flight(flight).map(|_| ())
}

/// Check a vehicle's parameters (`QuadParams`); the error's `field` is `params.<name>`.
#[pyfunction]
pub fn validate_params(params: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::params(params).map(|_| ())
}

/// Check the gains (`Gains`); the error's `field` is `gains.<name>`.
#[pyfunction]
pub fn validate_gains(gains: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::gains(gains).map(|_| ())
}

/// Check the rotors (`Actuators`); the error's `field` is `actuators.<name>`.
#[pyfunction]
pub fn validate_actuators(actuators: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::actuators(actuators).map(|_| ())
}

/// Add the constants to module `m`.
pub fn add_constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ENVELOPE", PyTuple::new(py, ENVELOPE)?)?;
    m.add("MAX_STEPS", MAX_STEPS)?;
    m.add("MAX_SUBSTEPS", MAX_SUBSTEPS)?;
    m.add("MAX_SEGMENTS", MAX_SEGMENTS)?;
    m.add("BYTES_PER_SAMPLE", TrajectoryRecorder::BYTES_PER_SAMPLE)?;
    let flags = PyDict::new(py);
    for (name, bit) in FLAGS {
        flags.set_item(name, bit)?;
    }
    m.add("FLAGS", flags)?;
    let layouts: Vec<&str> = Layout::ALL.iter().map(|l| l.name()).collect();
    m.add("LAYOUTS", PyTuple::new(py, layouts)?)?;
    let inputs: Vec<&str> = NetworkInputs::ALL.iter().map(|n| n.name()).collect();
    m.add("NETWORK_INPUTS", PyTuple::new(py, inputs)?)?;
    Ok(())
}
