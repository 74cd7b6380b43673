//! Whole flights from Python: configuration in, numpy arrays out, the GIL released while the
//! core flies.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadctl_core::closed_loop::{fly, Outcome, Status, Violation};
use quadctl_core::controller::{AnyController, ControllerKind};
use quadctl_core::recording::TrajectoryRecorder;
use quadctl_core::{Flight, Gains};

use crate::convert;
use crate::errors::{core_error, guarded, internal_error, parameter_error};

const STATE_NAMES: [&str; 13] = [
    "x", "y", "z", "phi", "theta", "psi", "xd", "yd", "zd", "phid", "thetad", "psid", "control",
];

/// Why a flight stopped early, in words.
pub fn describe(out: &Outcome) -> String {
    match (out.status, out.violation) {
        (Status::Completed, _) => String::new(),
        (Status::Diverged, Some(Violation { index: 12, .. })) => {
            format!("the control output became non-finite at t = {} s", out.t_violation)
        }
        (Status::Diverged, Some(v)) if v.bound.is_nan() => format!(
            "state {} became non-finite at t = {} s",
            STATE_NAMES[v.index], out.t_violation
        ),
        (Status::Diverged, Some(v)) => format!(
            "state {} = {:.6} left the flight envelope |{}| <= {} at t = {} s",
            STATE_NAMES[v.index], v.value, STATE_NAMES[v.index], v.bound, out.t_violation
        ),
        (Status::Diverged, None) => "diverged".to_string(),
    }
}

/// One flight of the core, recorded every `record_every`-th sample.
pub fn run_recorded(
    flight: &Flight,
    kind: ControllerKind,
    gains: &Gains,
    record_every: u64,
) -> Result<(Outcome, TrajectoryRecorder), String> {
    guarded("simulate", || {
        let mut c = AnyController::new(kind, &flight.params, gains, flight.rate_hz).map_err(|e| e.to_string())?;
        let mut rec = TrajectoryRecorder::new(flight.steps(), record_every);
        let out = fly(flight, &mut c, &mut rec);
        Ok((out, rec))
    })?
}

fn array2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = v.len() / cols;
    Ok(PyArray1::from_vec(py, v).reshape([rows, cols])?.into_any())
}

/// The recorded arrays and the outcome as the dictionary `quadctl.simulate` expects.
pub fn to_dict<'py>(py: Python<'py>, out: &Outcome, rec: TrajectoryRecorder) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, rec.t))?;
    d.set_item("state", array2(py, rec.state, 12)?)?;
    d.set_item("reference", array2(py, rec.reference, 12)?)?;
    d.set_item("control", array2(py, rec.control, 4)?)?;
    d.set_item("f_hat", array2(py, rec.f_hat, 3)?)?;
    d.set_item("w_norm", PyArray1::from_vec(py, rec.w_norm))?;
    d.set_item("attitude_command", array2(py, rec.attitude_command, 2)?)?;
    d.set_item("eta_r_dd", array2(py, rec.eta_r_dd, 3)?)?;
    d.set_item("flags", PyArray1::from_vec(py, rec.flags))?;
    d.set_item("noise", array2(py, rec.noise, 6)?)?;
    d.set_item(
        "status",
        match out.status {
            Status::Completed => "completed",
            Status::Diverged => "diverged",
        },
    )?;
    d.set_item("t_end", out.t_end)?;
    d.set_item("message", describe(out))?;
    Ok(d)
}

/// Fly `flight` (a configuration dict) with controller `controller`, keeping every
/// `record_every`-th sample. Returns a dict of arrays and the outcome.
#[pyfunction]
#[pyo3(signature = (flight, gains, controller, record_every=1))]
pub fn simulate<'py>(
    py: Python<'py>,
    flight: &Bound<'py, PyDict>,
    gains: &Bound<'py, PyDict>,
    controller: &str,
    record_every: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = ControllerKind::from_name(controller).map_err(|_| crate::unknown_controller(controller))?;
    if record_every < 1 {
        return Err(parameter_error(format!("record_every must be >= 1, got {record_every}")));
    }
    let f = convert::flight(flight)?;
    let g = convert::gains(gains)?;
    AnyController::new(kind, &f.params, &g, f.rate_hz).map_err(core_error)?;
    let (out, rec) = py
        .detach(|| run_recorded(&f, kind, &g, record_every as u64))
        .map_err(internal_error)?;
    to_dict(py, &out, rec)
}
