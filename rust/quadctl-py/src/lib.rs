//! `quadctl._core`: the Python extension module over `quadctl-core`.
//!
//! Thin by design: it converts configuration dictionaries and numpy arrays, runs the core with
//! the GIL released, catches any panic before it reaches Python and raises the exception
//! classes of `quadctl.errors`. Whole flights run in Rust; Python is called once per flight.

mod convert;
mod episodes;
mod errors;
mod estimator;
mod flights;
mod interrupt;
mod onboard;
mod python_controller;
mod recycled;
mod rules;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadctl_core::controller::guard::Input;
use quadctl_core::controller::{
    Controller, ControllerKind, Fault, GainDefault, GainRange, GAIN_FIELDS,
};
use quadctl_core::controller::{ControllerOptions, FlightController};
use quadctl_core::dynamics::{self, External};
use quadctl_core::{mixer, noise, RefSample, State, Trajectory};

use crate::convert::{fixed, vec3};
use crate::errors::{field_error, guarded, internal_error, parameter_error};

/// The 3x3 matrix `m` as a numpy array.
fn matrix3<'py>(
    py: Python<'py>,
    m: &nalgebra::Matrix3<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| internal_error(e.to_string()))
}

/// `M(eta)` of eq. (10).
#[pyfunction]
fn mass_matrix<'py>(
    py: Python<'py>,
    eta: &Bound<'py, PyAny>,
    params: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = convert::params(params)?;
    matrix3(py, &dynamics::mass_matrix(&vec3(eta, "eta")?, &p))
}

/// `C(eta, eta_dot)` (paper-notes.md).
#[pyfunction]
fn coriolis_matrix<'py>(
    py: Python<'py>,
    eta: &Bound<'py, PyAny>,
    eta_dot: &Bound<'py, PyAny>,
    params: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = convert::params(params)?;
    matrix3(
        py,
        &dynamics::coriolis_matrix(&vec3(eta, "eta")?, &vec3(eta_dot, "eta_dot")?, &p),
    )
}

/// The 12-state derivative (eqs. 6, 12, 26).
#[pyfunction]
#[pyo3(signature = (t, state, thrust, tau, params, force, torque, uncertainty=false))]
#[allow(clippy::too_many_arguments)]
fn state_derivative<'py>(
    py: Python<'py>,
    t: f64,
    state: &Bound<'py, PyAny>,
    thrust: f64,
    tau: &Bound<'py, PyAny>,
    params: &Bound<'py, PyDict>,
    force: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    uncertainty: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = convert::params(params)?;
    let s = State::from_column_slice(&fixed::<12>(state, "state")?);
    let tau = fixed::<3>(tau, "tau")?;
    let ext = External {
        force: vec3(force, "force")?,
        torque: vec3(torque, "torque")?,
        uncertainty,
    };
    let d = dynamics::state_derivative(t, &s, &[thrust, tau[0], tau[1], tau[2]], &p, &ext);
    Ok(PyArray1::from_slice(py, d.as_slice()))
}

/// Eq. (1): squared rotor speeds to `[T, tau1, tau2, tau3]`.
#[pyfunction]
fn mix<'py>(
    py: Python<'py>,
    omega_sq: &Bound<'py, PyAny>,
    params: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = convert::params(params)?;
    Ok(PyArray1::from_slice(
        py,
        &mixer::mix(&fixed::<4>(omega_sq, "omega_sq")?, &p),
    ))
}

/// Inverse of eq. (1): `[T, tau1, tau2, tau3]` to squared rotor speeds.
#[pyfunction]
fn unmix<'py>(
    py: Python<'py>,
    control: &Bound<'py, PyAny>,
    params: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = convert::params(params)?;
    Ok(PyArray1::from_slice(
        py,
        &mixer::unmix(&fixed::<4>(control, "control")?, &p),
    ))
}

/// Standard normals of control periods `0..periods` on the six channels, `(periods, 6)`.
#[pyfunction]
fn noise_block<'py>(
    py: Python<'py>,
    seed: u64,
    periods: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if periods > 100_000_000 {
        return Err(parameter_error("periods must be at most 1e8"));
    }
    let mut v: Vec<f64> = Vec::new();
    v.try_reserve_exact(6 * periods).map_err(|_| {
        parameter_error(format!(
            "noise_block: could not reserve {:.2} GB for {periods} periods",
            (48 * periods) as f64 / 1e9
        ))
    })?;
    py.detach(|| {
        v.extend(
            (0..periods as u64)
                .flat_map(|k| (0..6).map(move |c| noise::standard_normal(seed, k, c))),
        )
    });
    PyArray1::from_vec(py, v).reshape([periods, 6])
}

/// The reference of `trajectory` (a configuration dict) at each time in `t`, `(n, 12)`:
/// `[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]` per row.
#[pyfunction]
fn sample_trajectory<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyDict>,
    t: numpy::PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let tr = convert::trajectory(trajectory)?;
    let times = t.as_array();
    let mut out = Vec::new();
    out.try_reserve_exact(12 * times.len()).map_err(|_| {
        parameter_error(format!(
            "sample_trajectory: could not reserve {:.2} GB for {} samples",
            (96 * times.len()) as f64 / 1e9,
            times.len()
        ))
    })?;
    for &ti in times.iter() {
        out.extend_from_slice(&tr.sample(ti).to_array());
    }
    PyArray1::from_vec(py, out).reshape([times.len(), 12])
}

/// The names [`math_kernel`] accepts.
const MATH_KERNELS: [&str; 10] = [
    "sin",
    "cos",
    "exp",
    "tanh",
    "asin",
    "sqrt",
    "sin_lanes",
    "cos_lanes",
    "exp_lanes",
    "tanh_lanes",
];

/// One of the core's math kernels (`quadctl_core::math`) applied to every element of `x`, for
/// testing their accuracy against high-precision values. The `_lanes` names evaluate the
/// array four (`exp`: eight) elements at a time through the vectorised lane functions the model
/// uses, which must give the same bits as the scalar ones.
#[pyfunction]
fn math_kernel<'py>(
    py: Python<'py>,
    name: &str,
    x: numpy::PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    use quadctl_core::math;
    if !MATH_KERNELS.contains(&name) {
        return Err(parameter_error(format!(
            "name must be one of {}, got {name:?}",
            MATH_KERNELS.join(", ")
        )));
    }
    let input = x.as_array().to_vec();
    let out = py.detach(|| {
        let scalar = |f: fn(f64) -> f64| input.iter().map(|&v| f(v)).collect::<Vec<f64>>();
        match name {
            "sin" => scalar(math::sin),
            "cos" => scalar(math::cos),
            "exp" => scalar(math::exp),
            "tanh" => scalar(math::tanh),
            "asin" => scalar(math::asin),
            "sqrt" => scalar(math::sqrt),
            "sin_lanes" => lanes::<4>(&input, |v| math::sincos_lanes(v).0),
            "cos_lanes" => lanes::<4>(&input, |v| math::sincos_lanes(v).1),
            "exp_lanes" => lanes::<8>(&input, math::exp_lanes),
            _ => lanes::<4>(&input, math::tanh_lanes),
        }
    });
    Ok(PyArray1::from_vec(py, out))
}

/// `f` over `x` in chunks of `N` lanes, the last chunk padded with zeros.
fn lanes<const N: usize>(x: &[f64], f: impl Fn([f64; N]) -> [f64; N]) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len() + N);
    for chunk in x.chunks(N) {
        let mut lanes = [0.0; N];
        lanes[..chunk.len()].copy_from_slice(chunk);
        out.extend_from_slice(&f(lanes)[..chunk.len()]);
    }
    out
}

/// Seed of run `index` of a batch with base seed `base`.
#[pyfunction]
fn derive_seed(base: u64, index: u64) -> u64 {
    noise::derive_seed(base, index)
}

/// A controller of the core, for users who run their own loop.
#[pyclass(name = "Controller", module = "quadctl._core")]
struct PyController {
    inner: FlightController,
    options: ControllerOptions,
    kind: ControllerKind,
    rate_hz: f64,
    /// The arrays `update` returned, written again once their caller has dropped them.
    outputs: recycled::RecycledArrays<4>,
    /// The `t` of the last update since construction or `reset` (NaN: none yet). Each update
    /// is one control period later than the one before, so `t` must increase.
    last_t: f64,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (name, params, gains, rate_hz, actuators=None, output="thrust-torques", outer_rate_hz=None, attitude_loop=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        name: &str,
        params: &Bound<'_, PyDict>,
        gains: &Bound<'_, PyDict>,
        rate_hz: f64,
        actuators: Option<&Bound<'_, PyDict>>,
        output: &str,
        outer_rate_hz: Option<f64>,
        attitude_loop: Option<&str>,
    ) -> PyResult<Self> {
        let kind = ControllerKind::from_name(name).map_err(|_| unknown_controller(name))?;
        let p = convert::params(params)?;
        let g = convert::gains(gains)?;
        let a = actuators.map(convert::actuators).transpose()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(parameter_error(format!(
                "rate_hz must be finite and > 0, got {rate_hz}"
            )));
        }
        let options = convert::options_from("", output, outer_rate_hz, attitude_loop)?;
        let inner = FlightController::new(kind, &p, a, &g, rate_hz, &options)
            .map_err(errors::core_error)?;
        Ok(Self {
            inner,
            options,
            kind,
            rate_hz,
            outputs: recycled::RecycledArrays::new(py),
            last_t: f64::NAN,
        })
    }

    /// One control period, checked: `state` (12) and `setpoint` (12:
    /// `[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]`) to `[T, tau1, tau2, tau3]`. A
    /// non-finite input, or an update that would give a non-finite output or internal state,
    /// raises `ParameterError` and leaves the controller unchanged. `reference=` is the old
    /// name of `setpoint=` (deprecated). With `out=` (a writeable float64 array of 4) the
    /// output is written into `out`, which is returned, instead of into a new array; a refused
    /// update leaves `out` as it was. Without `out=`, a result array the caller has dropped is
    /// written again instead of a new one being made (`recycled.rs`).
    #[pyo3(signature = (t, state, setpoint=None, *, reference=None, out=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: &Bound<'py, PyAny>,
        setpoint: Option<&Bound<'py, PyAny>>,
        reference: Option<&Bound<'py, PyAny>>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let setpoint = match (setpoint, reference) {
            (Some(sp), None) => sp,
            (None, Some(r)) => {
                let category = py.get_type::<pyo3::exceptions::PyDeprecationWarning>();
                PyErr::warn(
                    py,
                    &category,
                    c"Controller.update(reference=...) is deprecated; the argument is now called setpoint",
                    1,
                )?;
                r
            }
            (Some(_), Some(_)) => return Err(pyo3::exceptions::PyTypeError::new_err(
                "Controller.update() got both setpoint and reference (the old name of setpoint)",
            )),
            (None, None) => {
                return Err(pyo3::exceptions::PyTypeError::new_err(
                    "Controller.update() missing required argument: 'setpoint'",
                ))
            }
        };
        let s = State::from_column_slice(&fixed::<12>(state, "state")?);
        let r = RefSample::from_array(&fixed::<12>(setpoint, "setpoint")?);
        let out = out
            .map(|o| convert::OutArray::of::<4>(o, "Controller.update(out=...)").map(|a| (o, a)))
            .transpose()?;
        // A non-finite t is the guard's to name; a finite one must come after the last.
        if t.is_finite() && t <= self.last_t {
            return Err(field_error(
                "t",
                format!(
                    "Controller.update: t = {t} is not after the last update's t = {}; the controller is \
                     unchanged (each update is the next control period; reset() starts again)",
                    self.last_t
                ),
            ));
        }
        let inner = &mut self.inner;
        let u = guarded("Controller.update", || inner.try_update(t, &s, &r))
            .map_err(internal_error)?
            .map_err(|fault| {
                parameter_error(format!("Controller.update: {}", fault_message(&fault)))
            })?;
        self.last_t = t;
        match out {
            Some((out, target)) => {
                target.write(&u)?;
                Ok(out.clone())
            }
            None => self.outputs.array(py, &u),
        }
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.last_t = f64::NAN;
    }

    /// What the last update computed besides its output.
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.inner.diagnostics();
        let out = PyDict::new(py);
        out.set_item("eta_r", PyArray1::from_slice(py, d.eta_r.as_slice()))?;
        out.set_item("eta_r_d", PyArray1::from_slice(py, d.eta_r_d.as_slice()))?;
        out.set_item("eta_r_dd", PyArray1::from_slice(py, d.eta_r_dd.as_slice()))?;
        out.set_item("f_hat", PyArray1::from_slice(py, d.f_hat.as_slice()))?;
        out.set_item("w_norm", d.w_norm)?;
        out.set_item(
            "attitude_command",
            PyArray1::from_slice(py, &d.attitude_command),
        )?;
        out.set_item("flags", d.flags)?;
        out.set_item(
            "rotor_commands",
            PyArray1::from_slice(py, &d.rotor_commands.unwrap_or([f64::NAN; 4])),
        )?;
        Ok(out)
    }

    #[getter]
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    #[getter]
    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// What `update` returns: `"thrust-torques"`, `"thrust-attitude"` or `"thrust-rates"`
    /// (with an onboard attitude loop, the output the loop takes; `update` then returns its
    /// `[T, tau]`).
    #[getter]
    fn output(&self) -> &'static str {
        self.options.output.name()
    }

    /// The position law's rate (Hz): `rate_hz` unless an `outer_rate_hz` was given.
    #[getter]
    fn outer_rate_hz(&self) -> f64 {
        self.options.outer_rate_hz.unwrap_or(self.rate_hz)
    }

    /// The onboard attitude loop's name, or `None`.
    #[getter]
    fn attitude_loop(&self) -> Option<&'static str> {
        self.options.attitude_loop.map(|k| k.name())
    }

    /// The last setpoint the controller sent its onboard attitude loop (`[T, phi_r, theta_r,
    /// psi_r]` or `[T, p_r, q_r, r_r]`), or `None` without one.
    fn setpoint<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.inner {
            FlightController::Onboard(c) => Some(PyArray1::from_slice(py, &c.setpoint())),
            FlightController::Alone(_) => None,
        }
    }
}

/// A refused update in the words of the Python API (the reference sample is the `setpoint`).
fn fault_message(fault: &Fault) -> String {
    match *fault {
        Fault::NonFiniteInput {
            input: Input::Reference,
            index,
            value,
        } => format!(
            "setpoint[{index}] ({}) is {}; the controller is unchanged",
            fault.component(),
            py_float(value)
        ),
        Fault::NonFiniteInput {
            input: Input::State,
            index,
            value,
        } => format!(
            "state[{index}] ({}) is {}; the controller is unchanged",
            fault.component(),
            py_float(value)
        ),
        Fault::NonFiniteInput { value, .. } => {
            format!("t is {}; the controller is unchanged", py_float(value))
        }
        _ => format!("{fault}; the controller is unchanged"),
    }
}

/// `nan`, `inf`, `-inf` as Python prints them.
fn py_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else {
        format!("{v}")
    }
}

pub(crate) fn unknown_controller(name: &str) -> PyErr {
    let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
    parameter_error(format!(
        "controller must be one of {}, got {name:?}",
        names.join(", ")
    ))
}

/// The core's default vehicle parameters (Table 1), for checking the Python defaults against.
#[pyfunction]
fn default_params<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    params_dict(py, &quadctl_core::QuadParams::default())
}

fn params_dict<'py>(py: Python<'py>, p: &quadctl_core::QuadParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("m", p.m),
        ("g", p.g),
        ("d", p.d),
        ("ixx", p.ixx),
        ("iyy", p.iyy),
        ("izz", p.izz),
        ("b", p.b),
        ("kappa", p.kappa),
        ("omega_max", p.omega_max),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The vehicle presets of the core (`quadctl_core::vehicle::PRESETS`), as dicts with `name`,
/// `params` and `actuators` (`None` for ideal actuation).
#[pyfunction]
fn vehicle_presets<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    quadctl_core::vehicle::PRESETS
        .iter()
        .map(|v| vehicle_dict(py, v))
        .collect()
}

/// One vehicle as [`vehicle_presets`] gives it.
fn vehicle_dict<'py>(
    py: Python<'py>,
    v: &quadctl_core::vehicle::Vehicle,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", v.name)?;
    d.set_item("params", params_dict(py, &v.params)?)?;
    match v.actuators {
        Some(a) => {
            let ad = PyDict::new(py);
            ad.set_item("omega_min", a.omega_min)?;
            ad.set_item("omega_max", a.omega_max)?;
            ad.set_item("motor_tau", a.motor_tau)?;
            ad.set_item("layout", a.layout.name())?;
            d.set_item("actuators", ad)?;
        }
        None => d.set_item("actuators", py.None())?,
    }
    Ok(d)
}

/// The core's default gains, for checking the Python defaults against.
#[pyfunction]
fn default_gains<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    gains_dict(py, &quadctl_core::Gains::default())
}

/// The gain rule (`quadctl_core::controller::gain_rule::vehicle_gains_flown`): the gains of
/// controller `name` for vehicle `params` with rotors `actuators` (`None`: the paper's gains)
/// at `rate_hz`, flown with `output` and `attitude_loop`.
#[pyfunction]
#[pyo3(signature = (name, params, actuators, rate_hz, output="thrust-torques", attitude_loop=None))]
fn vehicle_gains<'py>(
    py: Python<'py>,
    name: &str,
    params: &Bound<'py, PyDict>,
    actuators: Option<&Bound<'py, PyDict>>,
    rate_hz: f64,
    output: &str,
    attitude_loop: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = ControllerKind::from_name(name).map_err(|_| unknown_controller(name))?;
    let p = convert::params(params)?;
    let a = actuators.map(convert::actuators).transpose()?;
    let options = convert::options_from("", output, None, attitude_loop)?;
    let g = quadctl_core::controller::gain_rule::vehicle_gains_flown(
        kind,
        &p,
        a.as_ref(),
        rate_hz,
        &options,
    )
    .map_err(errors::core_error)?;
    gains_dict(py, &g)
}

/// Gains `g` as a dict with one key per gain of the core's table (`GAIN_FIELDS`): what
/// `convert::gains` reads back.
fn gains_dict<'py>(py: Python<'py>, g: &quadctl_core::Gains) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in GAIN_FIELDS {
        match f.default {
            GainDefault::Number(_) => d.set_item(f.name, g.get(f.name))?,
            GainDefault::Numbers(_) => {
                d.set_item(f.name, g.numbers(f.name).map(<[f64]>::to_vec))?
            }
            GainDefault::Name(_) => d.set_item(f.name, g.choice(f.name))?,
        }
    }
    Ok(d)
}

/// The core's gain table (`quadctl_core::controller::GAIN_FIELDS`), one dict per gain in the
/// order of the fields of `Gains`: `name`, `field` (`"gains.<name>"`, as errors name it),
/// `unit`, `doc`, `kind` (`"number"`, `"numbers"` or `"choice"`), `default` (a float, a list of
/// `length` floats or a name), `range` (`"positive"`, `"non_negative"`, `"finite"`, `"within"`
/// or `"one_of"`), `allowed` (the range in the words of the error), `lo`, `hi`, `hi_open` (for
/// `"within"`, else `None`) and `choices` (for `"one_of"`, else `None`).
#[pyfunction]
fn gain_fields(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let mut out = Vec::new();
    for f in GAIN_FIELDS {
        let d = PyDict::new(py);
        d.set_item("name", f.name)?;
        d.set_item("field", f.field)?;
        d.set_item("unit", f.unit)?;
        d.set_item("doc", f.doc)?;
        match f.default {
            GainDefault::Number(v) => {
                d.set_item("kind", "number")?;
                d.set_item("default", v)?;
                d.set_item("length", py.None())?;
            }
            GainDefault::Numbers(v) => {
                d.set_item("kind", "numbers")?;
                d.set_item("default", v.to_vec())?;
                d.set_item("length", v.len())?;
                if f.name == "centers" {
                    d.set_item("lengths", quadctl_core::controller::NETWORK_SIZES.to_vec())?;
                }
            }
            GainDefault::Name(v) => {
                d.set_item("kind", "choice")?;
                d.set_item("default", v)?;
                d.set_item("length", py.None())?;
            }
        }
        let (range, within, choices) = match f.range {
            GainRange::Positive => ("positive", None, None),
            GainRange::NonNegative => ("non_negative", None, None),
            GainRange::Finite => ("finite", None, None),
            GainRange::Within {
                lo, hi, hi_open, ..
            } => ("within", Some((lo, hi, hi_open)), None),
            GainRange::OneOf(names) => ("one_of", None, Some(names.to_vec())),
        };
        d.set_item("range", range)?;
        d.set_item("allowed", f.range.allowed())?;
        d.set_item("lo", within.map(|w| w.0))?;
        d.set_item("hi", within.map(|w| w.1))?;
        d.set_item("hi_open", within.map(|w| w.2))?;
        d.set_item("choices", choices)?;
        out.push(d);
    }
    Ok(out)
}

/// Names of the controllers the core implements.
#[pyfunction]
fn controller_names() -> Vec<&'static str> {
    ControllerKind::ALL.iter().map(|k| k.name()).collect()
}

/// Raise a panic inside the guarded region, to show that it arrives as `InternalError`.
#[pyfunction]
fn _debug_panic(py: Python<'_>) -> PyResult<()> {
    py.detach(|| guarded("_debug_panic", || panic!("deliberate panic for testing")))
        .map_err(internal_error)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(coriolis_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(state_derivative, m)?)?;
    m.add_function(wrap_pyfunction!(mix, m)?)?;
    m.add_function(wrap_pyfunction!(unmix, m)?)?;
    m.add_function(wrap_pyfunction!(noise_block, m)?)?;
    m.add_function(wrap_pyfunction!(derive_seed, m)?)?;
    m.add_function(wrap_pyfunction!(sample_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(math_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(controller_names, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(default_gains, m)?)?;
    m.add_function(wrap_pyfunction!(gain_fields, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_presets, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_gains, m)?)?;
    m.add_function(wrap_pyfunction!(_debug_panic, m)?)?;
    m.add_function(wrap_pyfunction!(flights::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(flights::validate_job, m)?)?;
    m.add_function(wrap_pyfunction!(flights::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(flights::spare_recording_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(python_controller::simulate_python, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_flight, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_params, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_gains, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_actuators, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_axis, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_disturbances, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_noise, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_wind, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_sensors, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_rate, m)?)?;
    m.add_function(wrap_pyfunction!(rules::validate_controller_options, m)?)?;
    m.add_function(wrap_pyfunction!(rules::vehicle_preset, m)?)?;
    m.add_function(wrap_pyfunction!(rules::default_reward_weights, m)?)?;
    m.add_function(wrap_pyfunction!(onboard::validate_imu, m)?)?;
    m.add_function(wrap_pyfunction!(onboard::validate_position_sensor, m)?)?;
    m.add_function(wrap_pyfunction!(onboard::sensor_presets, m)?)?;
    m.add_function(wrap_pyfunction!(onboard::sample_sensor_suite, m)?)?;
    m.add_function(wrap_pyfunction!(onboard::replay_estimator, m)?)?;
    rules::add_constants(m)?;
    m.add_class::<PyController>()?;
    m.add_class::<episodes::PyEpisodes>()?;
    m.add_class::<estimator::PyEstimator>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
