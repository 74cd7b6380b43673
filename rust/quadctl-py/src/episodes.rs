//! `quadctl._core.Episodes`: N vehicles of a learning environment (`quadctl_core::episode`)
//! stepped together, numpy arrays in and out, the GIL released while the plants step. The
//! `quadctl.gym` environments (docs/gym.md) are thin Python classes over it: the single
//! environment holds one vehicle, the vector environment N, stepped on `workers` threads
//! (each vehicle's step is its own, so the results do not depend on how many).

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use quadctl_core::closed_loop::check_envelope;
use quadctl_core::episode::{
    ActionMode, Episode, EpisodeConfig, ObservationMode, Onboard, RewardWeights, StepOutcome,
    SENSOR_OBSERVATION,
};
use quadctl_core::State;

use crate::convert;
use crate::errors::{core_error, guarded, internal_error, name_error, parameter_error};
use crate::rules;

/// A run of consecutive vehicles for one thread: the index of its first vehicle, the vehicles,
/// their onboard loops (none without an estimator), outcomes and observations.
type Run<'a> = (
    usize,
    &'a mut [Episode],
    &'a mut [Onboard],
    &'a mut [StepOutcome],
    &'a mut [f32],
);

/// Most vehicles one `Episodes` holds.
const MAX_ENVS: usize = 1 << 20;

/// N episodes of one environment configuration.
#[pyclass(name = "Episodes", module = "quadctl._core")]
pub struct PyEpisodes {
    cfg: EpisodeConfig,
    envs: Vec<Episode>,
    /// Each vehicle's onboard sensors and estimator, for a flight with a sensor suite; else
    /// empty.
    onboard: Vec<Onboard>,
    /// The threads a step runs on: the calling thread and `workers - 1` started for the step
    /// (threads of a pool would spin between steps, on the cores the policy then runs on).
    workers: usize,
}

/// The default weights with those of `d` set by name (`RewardWeights::set`, which refuses an
/// unknown name; `EpisodeConfig::validate` checks the values).
fn reward_weights(d: &Bound<'_, PyDict>) -> PyResult<RewardWeights> {
    let mut w = RewardWeights::default();
    for key in d.keys() {
        let name: String = key
            .extract()
            .map_err(|_| parameter_error("reward: the weights' names must be strings"))?;
        let value: f64 = convert::get(d, "reward", &name)?;
        w.set(&name, value).map_err(|e| name_error(e, &name))?;
    }
    Ok(w)
}

/// The actions `(N, 4)` as rows of f64: float32 or float64, any layout; a non-finite entry is
/// an error naming the vehicle.
fn read_actions(actions: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<[f64; 4]>> {
    let mut rows = Vec::with_capacity(n);
    if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f32>>() {
        check_shape(a.shape(), n)?;
        let a = a.as_array();
        rows.extend(
            a.rows()
                .into_iter()
                .map(|r| [0, 1, 2, 3].map(|j| r[j] as f64)),
        );
    } else if let Ok(a) = actions.extract::<PyReadonlyArray2<'_, f64>>() {
        check_shape(a.shape(), n)?;
        let a = a.as_array();
        rows.extend(a.rows().into_iter().map(|r| [0, 1, 2, 3].map(|j| r[j])));
    } else {
        return Err(parameter_error(format!(
            "actions must be a float32 or float64 array of shape ({n}, 4)"
        )));
    }
    if let Some(i) = rows.iter().position(|r| r.iter().any(|v| !v.is_finite())) {
        return Err(parameter_error(format!(
            "actions[{i}] = {:?} is not finite",
            rows[i]
        )));
    }
    Ok(rows)
}

fn check_shape(shape: &[usize], n: usize) -> PyResult<()> {
    if shape != [n, 4] {
        return Err(parameter_error(format!(
            "actions must have shape ({n}, 4), got {shape:?}"
        )));
    }
    Ok(())
}

#[pymethods]
impl PyEpisodes {
    /// `Episodes(flight, gains, num_envs, action, decimation, max_steps, limits, reward,
    /// observe="state")`: `flight` and `gains` as for `simulate`; `action` is `"wrench"`,
    /// `"rotors"` or `"attitude"`; `limits` holds `max_tilt`, `max_position_error`,
    /// `max_attitude`; `reward` the weights to change from their defaults
    /// (`default_reward_weights`) by name; `observe` is `"state"`, `"estimate"` or `"sensors"`;
    /// `workers` the threads a step runs on (1 to 1024; the vehicles split in equal runs).
    #[new]
    #[pyo3(signature = (flight, gains, num_envs, action, decimation, max_steps, limits, reward, observe="state", workers=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        flight: &Bound<'_, PyDict>,
        gains: &Bound<'_, PyDict>,
        num_envs: usize,
        action: &str,
        decimation: u32,
        max_steps: u64,
        limits: &Bound<'_, PyDict>,
        reward: &Bound<'_, PyDict>,
        observe: &str,
        workers: usize,
    ) -> PyResult<Self> {
        if !(1..=MAX_ENVS).contains(&num_envs) {
            return Err(parameter_error(format!(
                "num_envs must be in [1, {MAX_ENVS}], got {num_envs}"
            )));
        }
        rules::check_workers(workers)?;
        let mode = ActionMode::named(action).map_err(|e| name_error(e, action))?;
        let observe = ObservationMode::named(observe).map_err(|e| name_error(e, observe))?;
        convert::refuse_controller_options(
            flight,
            "an environment's policy is its controller, its action the command \
             (action='attitude' hands an attitude to the attitude law)",
            "",
        )?;
        let c = "limits";
        let cfg = EpisodeConfig {
            flight: convert::flight(flight)?,
            gains: convert::gains(gains)?,
            mode,
            decimation,
            max_steps,
            max_tilt: convert::get(limits, c, "max_tilt")?,
            max_position_error: convert::get(limits, c, "max_position_error")?,
            max_attitude: convert::get(limits, c, "max_attitude")?,
            reward: reward_weights(reward)?,
            observe,
        }
        .validate()
        .map_err(core_error)?;
        let mut envs = Vec::new();
        envs.try_reserve_exact(num_envs)
            .map_err(|_| parameter_error(format!("cannot allocate {num_envs} episodes")))?;
        envs.resize(num_envs, Episode::new(&cfg));
        let mut onboard = Vec::new();
        if let Some(o) = Onboard::new(&cfg) {
            onboard.try_reserve_exact(num_envs).map_err(|_| {
                parameter_error(format!(
                    "cannot allocate the onboard sensors of {num_envs} episodes"
                ))
            })?;
            onboard.resize(num_envs, o);
        }
        Ok(Self {
            cfg,
            envs,
            onboard,
            workers,
        })
    }

    /// Start new episodes: vehicle `indices[i]` from `states[i]` (12) with seed `seeds[i]`.
    fn reset(
        &mut self,
        indices: PyReadonlyArray1<'_, i64>,
        states: PyReadonlyArray2<'_, f64>,
        seeds: PyReadonlyArray1<'_, u64>,
    ) -> PyResult<()> {
        let (idx, s, seeds) = (indices.as_array(), states.as_array(), seeds.as_array());
        let m = idx.len();
        if s.shape() != [m, 12] || seeds.len() != m {
            return Err(parameter_error(format!(
                "reset needs states of shape ({m}, 12) and {m} seeds for {m} indices, got {:?} and {}",
                s.shape(),
                seeds.len()
            )));
        }
        let mut checked = Vec::with_capacity(m);
        for i in 0..m {
            let k = idx[i];
            if k < 0 || k as usize >= self.envs.len() {
                return Err(parameter_error(format!(
                    "indices[{i}] = {k} is not a vehicle (0 <= index < {})",
                    self.envs.len()
                )));
            }
            let s0 = State::from_fn(|j, _| s[[i, j]]);
            if let Some(v) = check_envelope(&s0) {
                return Err(parameter_error(format!(
                    "states[{i}][{}] = {} is outside the flight envelope",
                    v.index, v.value
                )));
            }
            checked.push((k as usize, s0, seeds[i]));
        }
        for (k, s0, seed) in checked {
            self.envs[k].reset(&self.cfg, self.onboard.get_mut(k), &s0, seed);
        }
        Ok(())
    }

    /// The observations `(N, 19)` (`"sensors"`: `(N, 32)`) float32
    /// (`quadctl_core::episode::Episode::observe`).
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let len = self.cfg.observe.size();
        let mut out = vec![0.0f32; self.envs.len() * len];
        fill_observations(&self.envs, &self.onboard, &self.cfg, &mut out);
        Ok(PyArray1::from_vec(py, out)
            .reshape([self.envs.len(), len])?
            .into_any())
    }

    /// One policy step of every vehicle with `actions` `(N, 4)`; a vehicle whose `skip` entry
    /// is true does not move (reward 0, not terminated, not truncated: the step after an
    /// automatic reset). Returns `(observations (N, 19) float32, rewards (N,) float64,
    /// terminated (N,) bool, truncated (N,) bool)`.
    #[pyo3(signature = (actions, skip=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        skip: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.envs.len();
        let actions = read_actions(actions, n)?;
        let skip: Vec<bool> = match &skip {
            Some(s) if s.len() == n => s.as_array().iter().copied().collect(),
            Some(s) => {
                return Err(parameter_error(format!(
                    "skip must have {n} entries, got {}",
                    s.len()
                )))
            }
            None => vec![false; n],
        };
        let len = self.cfg.observe.size();
        let mut obs = vec![0.0f32; n * len];
        // A skipped vehicle's outcome: reward 0, not terminated, not truncated.
        let mut outcomes = vec![
            StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: false,
            };
            n
        ];
        let cfg = self.cfg;
        let (envs, onboard, workers) = (&mut self.envs, &mut self.onboard, self.workers);
        py.detach(|| {
            guarded("Episodes.step", || {
                let work = Work {
                    cfg: &cfg,
                    actions: &actions,
                    skip: &skip,
                };
                // One run of consecutive vehicles a thread: the same steps in any order.
                let chunk = n.div_ceil(workers.min(n));
                let mut onboard_runs = onboard.chunks_mut(chunk);
                let mut runs = envs
                    .chunks_mut(chunk)
                    .zip(outcomes.chunks_mut(chunk))
                    .zip(obs.chunks_mut(chunk * len))
                    .enumerate()
                    .map(|(j, ((e, out), ob))| {
                        let o = onboard_runs.next().unwrap_or(&mut []);
                        (j * chunk, e, o, out, ob)
                    });
                let first = runs.next();
                // Each further run waits in a slot for its thread; one whose thread the system
                // refused stays there, and the calling thread flies it after its own.
                let slots: Vec<Mutex<Option<Run>>> =
                    runs.map(|run| Mutex::new(Some(run))).collect();
                let take = |slot: &Mutex<Option<Run>>| {
                    let run = slot.lock().map_or(None, |mut run| run.take());
                    if let Some((at, e, o, out, ob)) = run {
                        work.run(at, e, o, out, ob);
                    }
                };
                std::thread::scope(|scope| {
                    let mut refused = Vec::new();
                    for slot in &slots {
                        let take = &take;
                        let thread = std::thread::Builder::new();
                        if thread.spawn_scoped(scope, move || take(slot)).is_err() {
                            refused.push(slot);
                        }
                    }
                    if let Some((at, e, o, out, ob)) = first {
                        work.run(at, e, o, out, ob);
                    }
                    refused.into_iter().for_each(take);
                });
            })
        })
        .map_err(internal_error)?;
        let reward: Vec<f64> = outcomes.iter().map(|o| o.reward).collect();
        let terminated: Vec<bool> = outcomes.iter().map(|o| o.terminated).collect();
        let truncated: Vec<bool> = outcomes.iter().map(|o| o.truncated).collect();
        let obs = PyArray1::from_vec(py, obs).reshape([n, len])?;
        PyTuple::new(
            py,
            [
                obs.into_any(),
                PyArray1::from_vec(py, reward).into_any(),
                PyArray1::from_vec(py, terminated).into_any(),
                PyArray1::from_vec(py, truncated).into_any(),
            ],
        )
    }

    /// The true states `(N, 12)`.
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self
            .envs
            .iter()
            .flat_map(|e| e.state().iter().copied().collect::<Vec<_>>())
            .collect();
        Ok(PyArray1::from_vec(py, v)
            .reshape([self.envs.len(), 12])?
            .into_any())
    }

    /// The onboard estimator's 12-state of every vehicle `(N, 12)` float64: what the actions are
    /// carried out on; an error for a flight without an estimator.
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut v = Vec::with_capacity(12 * self.onboard.len());
        for o in &self.onboard {
            v.extend(o.estimate().into_iter().flat_map(|s| s.iter().copied()));
        }
        if self.onboard.is_empty() || v.len() != 12 * self.envs.len() {
            return Err(parameter_error(
                "the episodes' scenario has no onboard estimator (Scenario.sensor_suite.estimator)",
            ));
        }
        Ok(PyArray1::from_vec(py, v)
            .reshape([self.envs.len(), 12])?
            .into_any())
    }

    /// The position error `|xi_r - xi|` of each vehicle's true state (m), `(N,)`.
    fn position_errors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let cfg = &self.cfg;
        PyArray1::from_vec(
            py,
            self.envs.iter().map(|e| e.position_error(cfg)).collect(),
        )
    }

    /// The rotor speeds `(N, 4)` (rad/s; zeros on the ideal plant).
    fn rotor_speeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self.envs.iter().flat_map(|e| e.rotor_speeds()).collect();
        Ok(PyArray1::from_vec(py, v)
            .reshape([self.envs.len(), 4])?
            .into_any())
    }

    /// Time since each vehicle's reset (s), `(N,)`.
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.envs.iter().map(|e| e.time(&self.cfg)).collect())
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The action that holds a level hover (zeros except in rotor-speed mode).
    #[getter]
    fn hover_action(&self) -> [f64; 4] {
        self.cfg.hover_action()
    }

    /// The upper bounds of the observation's components (19 values; `"sensors"`: 32).
    #[getter]
    fn observation_bounds(&self) -> Vec<f64> {
        self.cfg.observe.high().to_vec()
    }

    /// The lower bounds of the observation's components.
    #[getter]
    fn observation_lows(&self) -> Vec<f64> {
        self.cfg.observe.low().to_vec()
    }

    /// What the policy observes: `"state"`, `"estimate"` or `"sensors"`.
    #[getter]
    fn observe_mode(&self) -> &'static str {
        self.cfg.observe.name()
    }

    /// `[d b W^2, d b W^2, 2 kappa W^2]` (N m): body moments of the actions `+-1` (wrench mode).
    #[getter]
    fn max_moments(&self) -> [f64; 3] {
        self.cfg.max_moments()
    }

    /// Seconds per policy step.
    #[getter]
    fn step_period(&self) -> f64 {
        self.cfg.step_period()
    }
}

/// What one policy step gives every vehicle: its action and whether it sits the step out.
struct Work<'a> {
    cfg: &'a EpisodeConfig,
    actions: &'a [[f64; 4]],
    skip: &'a [bool],
}

impl Work<'_> {
    /// Step the vehicles `envs` (the batch's from `first` on; `onboard` empty or one each),
    /// writing their outcomes and then their observations.
    fn run(
        &self,
        first: usize,
        envs: &mut [Episode],
        onboard: &mut [Onboard],
        outcomes: &mut [StepOutcome],
        obs: &mut [f32],
    ) {
        for (j, (env, out)) in envs.iter_mut().zip(outcomes.iter_mut()).enumerate() {
            let i = first + j;
            if !self.skip[i] {
                *out = env.step(self.cfg, onboard.get_mut(j), &self.actions[i]);
            }
        }
        fill_observations(envs, onboard, self.cfg, obs);
    }
}

/// Every vehicle's observation, row after row, as float32; `onboard` is empty or one per vehicle.
fn fill_observations(envs: &[Episode], onboard: &[Onboard], cfg: &EpisodeConfig, out: &mut [f32]) {
    let len = cfg.observe.size();
    let mut o = [0.0; SENSOR_OBSERVATION];
    let o = &mut o[..len];
    for (i, (env, row)) in envs.iter().zip(out.chunks_exact_mut(len)).enumerate() {
        env.observe(cfg, onboard.get(i), o);
        for (dst, src) in row.iter_mut().zip(o.iter()) {
            *dst = *src as f32;
        }
    }
}
