//! The core's rules for Python: the constants that Python reads instead of repeating them
//! (controller names, flag bits, layouts, the flight envelope, limits, bytes per recorded
//! sample, the disturbance channels, the gym's action modes and reward weights) and the
//! checks of a flight configuration and of each of its parts, so that every range is the
//! core's: Python checks only types and shapes, then asks here.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyModule, PyTuple};
use quadctl_core::closed_loop::{ENVELOPE, MAX_STEPS, MAX_SUBSTEPS};
use quadctl_core::controller::{check_rate, NetworkInputs, FLAGS};
use quadctl_core::disturbance::CHANNELS;
use quadctl_core::episode::{ActionMode, RewardWeights};
use quadctl_core::mixer::Layout;
use quadctl_core::recording::TrajectoryRecorder;
use quadctl_core::trajectory::{MAX_PIECES, MAX_SEGMENTS};
use quadctl_core::vehicle;

use crate::convert;
use crate::errors::{core_error, field_error, name_error};

/// Check a flight configuration dict (what `quadctl._bridge.flight_config` builds) as the core
/// checks every flight (`Flight::validate`): `None`, or a `ParameterError` whose `field` names
/// the value (e.g. `"initial_state.phi"`, `"actuators.motor_tau"`).
#[pyfunction]
pub fn validate_flight(flight: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::flight_with_options(flight).map(|_| ())
}

/// Check controller options (`output`, `outer_rate_hz`, `attitude_loop`) by the rules that
/// depend neither on the controller nor on the control rate (`ControllerOptions::check_alone`);
/// the error's `field` is `controller_options.<name>`. The outer rate against the control
/// rate is the flight's check (`validate_flight`), the output against the controller its
/// build's.
#[pyfunction]
#[pyo3(signature = (output, outer_rate_hz=None, attitude_loop=None))]
pub fn validate_controller_options(
    output: &str,
    outer_rate_hz: Option<f64>,
    attitude_loop: Option<&str>,
) -> PyResult<()> {
    let prefix = convert::OPTIONS_IN_FLIGHT;
    convert::options_from(prefix, output, outer_rate_hz, attitude_loop)?
        .check_alone()
        .map(|_| ())
        .map_err(|e| convert::option_error(prefix, e, None))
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

/// Check one axis `[offset, rate, a, b]` of a harmonic trajectory (`Axis`); the error's
/// `field` is `axis.<name>`.
#[pyfunction]
pub fn validate_axis(axis: &Bound<'_, PyAny>) -> PyResult<()> {
    convert::axis(axis)?
        .validate()
        .map(|_| ())
        .map_err(core_error)
}

/// Check a trajectory dict (`Harmonic`, `Waypoints`); the error's `field` is
/// `trajectory.<name>` (`trajectory.x.a`, `trajectory.durations[1]`).
#[pyfunction]
pub fn validate_trajectory(trajectory: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::trajectory(trajectory).map(|_| ())
}

/// Check the steps `magnitude`, `onset` (`Disturbances`); the error's `field` is
/// `disturbances.<name>[<channel>]`.
#[pyfunction]
pub fn validate_disturbances(disturbances: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::disturbances(disturbances, "disturbances")?
        .validate()
        .map(|_| ())
        .map_err(core_error)
}

/// Check the force/torque noise `sd`, `seed` (`Noise`); the error's `field` is
/// `noise.sd[<channel>]`.
#[pyfunction]
pub fn validate_noise(noise: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::noise(noise)?
        .validate()
        .map(|_| ())
        .map_err(core_error)
}

/// Check the wind (`Wind`); the error's `field` is `wind.<name>`.
#[pyfunction]
pub fn validate_wind(wind: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::wind(wind)?
        .validate()
        .map(|_| ())
        .map_err(core_error)
}

/// Check the sensors (`Sensors`); the error's `field` is `sensors.noise_sd[<index>]`.
#[pyfunction]
pub fn validate_sensors(sensors: &Bound<'_, PyDict>) -> PyResult<()> {
    convert::sensors(sensors)?
        .validate()
        .map(|_| ())
        .map_err(core_error)
}

/// Check a control rate (`controller::check_rate`, the rule of every flight and controller):
/// `rate_hz` itself, or a `ParameterError` whose `field` is `rate_hz`.
#[pyfunction]
pub fn validate_rate(rate_hz: f64) -> PyResult<f64> {
    check_rate(rate_hz).map_err(core_error)
}

/// The vehicle preset called `name` (`vehicle::named`) as `vehicle_presets` gives it, or a
/// `ParameterError` whose `field` is `vehicle`, listing the presets.
#[pyfunction]
pub fn vehicle_preset<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let v = vehicle::named(name).map_err(|e| name_error(e, name))?;
    crate::vehicle_dict(py, &v)
}

/// The default reward weights of the gym's episodes (`RewardWeights::default`), by name.
#[pyfunction]
pub fn default_reward_weights(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let w = RewardWeights::default();
    for (name, v) in RewardWeights::NAMES.iter().zip(w.to_array()) {
        d.set_item(name, v)?;
    }
    Ok(d)
}

/// Most threads a batch or a vector environment may run on (it is no machine's count of
/// cores); `quadctl.flights.workers` reads it.
pub const MAX_WORKERS: usize = 1024;

/// `workers` threads, if in `[1, MAX_WORKERS]`; else a `ParameterError` naming `workers`.
pub fn check_workers(workers: usize) -> PyResult<()> {
    if (1..=MAX_WORKERS).contains(&workers) {
        Ok(())
    } else {
        Err(field_error(
            "workers",
            format!("workers must be in [1, {MAX_WORKERS}], got {workers}"),
        ))
    }
}

/// Add the constants to module `m`.
pub fn add_constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ENVELOPE", PyTuple::new(py, ENVELOPE)?)?;
    m.add("MAX_STEPS", MAX_STEPS)?;
    m.add("MAX_SUBSTEPS", MAX_SUBSTEPS)?;
    m.add("MAX_SEGMENTS", MAX_SEGMENTS)?;
    m.add("MAX_PIECES", MAX_PIECES)?;
    m.add("MAX_WORKERS", MAX_WORKERS)?;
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
    m.add("CHANNELS", PyTuple::new(py, CHANNELS)?)?;
    m.add("ACTION_MODES", PyTuple::new(py, ActionMode::NAMES)?)?;
    m.add("VEHICLES", PyTuple::new(py, vehicle::NAMES)?)?;
    m.add(
        "OBSERVATION_MODES",
        PyTuple::new(py, quadctl_core::episode::ObservationMode::NAMES)?,
    )?;
    Ok(())
}
