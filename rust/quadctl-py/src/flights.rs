//! Whole flights from Python, one or many: configuration in, numpy arrays and metrics out,
//! the GIL released while the core flies. Many flights run on a rayon pool; each flight is
//! independent, so results are bit-identical whatever the number of threads. Ctrl-C stops the
//! work within about 0.1 s and raises `KeyboardInterrupt` (`crate::interrupt`).

use std::sync::atomic::{AtomicBool, Ordering};

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use quadctl_core::closed_loop::{fly, fly_pair, Outcome, Recorder, Sample, Status, Violation};
use quadctl_core::controller::{Controller, ControllerKind, ControllerOptions, FlightController};
use quadctl_core::metrics::{ErrorSummary, FlightMetrics, MetricsConfig, MetricsRecorder};
use quadctl_core::recording::{
    CachedStores, ColumnRecorder, Columns, ColumnsAndMetrics, ReserveError, RowStore,
    TrajectoryRecorder, FIELDS,
};
use quadctl_core::{Flight, Gains};
use rayon::prelude::*;

use crate::convert;
use crate::errors::{guarded, internal_error, parameter_error};
use crate::interrupt::{run_interruptible, StopOnAbort};
use crate::rules;

const STATE_NAMES: [&str; 13] = [
    "x", "y", "z", "phi", "theta", "psi", "xd", "yd", "zd", "phid", "thetad", "psid", "control",
];
const CHANNELS: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];

/// A number for a message: plain for ordinary magnitudes, scientific for huge ones.
fn number(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{}", (v * 1e6).round() / 1e6)
    } else {
        format!("{v:.6e}")
    }
}

/// Why a flight stopped early, in words.
pub fn describe(out: &Outcome) -> String {
    let at = number(out.t_violation);
    match (out.status, out.violation) {
        (Status::Completed, _) => String::new(),
        (Status::Diverged, Some(Violation { index: 12, .. })) => {
            format!("the control output became non-finite at t = {at} s")
        }
        (Status::Diverged, Some(v)) if v.bound.is_nan() => {
            format!(
                "state {} became non-finite at t = {at} s",
                STATE_NAMES[v.index]
            )
        }
        (Status::Diverged, Some(v)) => format!(
            "state {} = {} left the flight envelope |{}| <= {} at t = {at} s",
            STATE_NAMES[v.index],
            number(v.value),
            STATE_NAMES[v.index],
            v.bound
        ),
        (Status::Diverged, None) => "diverged".to_string(),
        (Status::Faulted, _) => match out.fault {
            Some(f @ quadctl_core::controller::Fault::NonFiniteState { .. }) => format!(
                "the controller's update at t = {at} s was refused: {f} (the sample is not recorded)"
            ),
            Some(f) => format!(
                "the controller's input became non-finite at t = {at} s: {f} (the sample is not recorded)"
            ),
            None => format!("the controller faulted at t = {at} s"),
        },
        (Status::Interrupted, _) => format!("interrupted at t = {at} s"),
    }
}

/// Why a flight gave no output.
pub(crate) enum Failure {
    /// The core refused the configuration (status `"invalid"`).
    Invalid(String),
    /// The recorded arrays could not be reserved.
    Memory(String),
    /// The work was interrupted before this flight ran.
    Interrupted,
    /// A bug inside the core: a caught panic (status `"error"`).
    Internal(String),
}

impl Failure {
    fn status(&self) -> &'static str {
        match self {
            Failure::Invalid(_) => "invalid",
            Failure::Interrupted => "interrupted",
            Failure::Memory(_) | Failure::Internal(_) => "error",
        }
    }

    fn message(&self) -> String {
        match self {
            Failure::Invalid(m) | Failure::Memory(m) | Failure::Internal(m) => m.clone(),
            Failure::Interrupted => "interrupted".into(),
        }
    }

    /// The exception `quadctl.simulate` raises for it.
    pub(crate) fn into_err(self) -> PyErr {
        match self {
            Failure::Invalid(m) | Failure::Memory(m) => parameter_error(m),
            Failure::Interrupted => internal_error("interrupted without a signal"),
            Failure::Internal(m) => internal_error(m),
        }
    }
}

/// One flight to run: the checked configuration.
pub struct Job {
    flight: Flight,
    kind: ControllerKind,
    gains: Gains,
    options: ControllerOptions,
}

/// What a flight returns: its outcome, its metrics and, unless metrics only, its samples.
pub(crate) struct FlightOutput {
    pub(crate) outcome: Outcome,
    metrics: FlightMetrics,
    recording: Option<TrajectoryRecorder>,
}

impl Job {
    fn parse(
        flight: &Bound<'_, PyDict>,
        gains: &Bound<'_, PyDict>,
        controller: &str,
    ) -> PyResult<Self> {
        let kind = ControllerKind::from_name(controller)
            .map_err(|_| crate::unknown_controller(controller))?;
        let (flight, options) = convert::flight_with_options(flight)?;
        let gains = convert::gains(gains)?;
        let job = Self {
            flight,
            kind,
            gains,
            options,
        };
        // Refused here, before anything flies, if the gains do not suit the vehicle or rate.
        job.controller()
            .map_err(|e| convert::option_error(convert::OPTIONS_IN_FLIGHT, e, None))?;
        Ok(job)
    }

    /// The job's controller, built for its vehicle and rate as its options say (output, the
    /// position law's rate, an onboard attitude loop). It knows the vehicle's rotors when
    /// the plant has them (a flight computer knows its motors) and allocates to them.
    fn controller(&self) -> Result<FlightController, quadctl_core::CoreError> {
        FlightController::new(
            self.kind,
            &self.flight.params,
            self.flight.plant.actuators,
            &self.gains,
            self.flight.rate_hz,
            &self.options,
        )
    }

    /// Fly it, keeping every `every`-th sample (`None`: metrics only); the flight stops early
    /// once `abort` is set.
    fn run(
        &self,
        every: Option<u64>,
        cfg: MetricsConfig,
        abort: &AtomicBool,
    ) -> Result<FlightOutput, Failure> {
        if abort.load(Ordering::Relaxed) {
            return Err(Failure::Interrupted);
        }
        let invalid = |e: quadctl_core::CoreError| Failure::Invalid(e.to_string());
        guarded("simulate", || {
            let mut c = self.controller().map_err(invalid)?;
            fly_recorded(&self.flight, &mut c, every, cfg, abort)
        })
        .map_err(Failure::Internal)?
    }

    /// [`run`](Self::run) of this job and of `other`, side by side on this thread
    /// ([`fly_recorded_pair`]): the same outputs. Should the pair fail inside the core, each
    /// job runs again alone, so that the failure is the failing job's only.
    fn run_pair(
        &self,
        other: &Job,
        every: Option<u64>,
        cfg: MetricsConfig,
        abort: &AtomicBool,
    ) -> [Result<FlightOutput, Failure>; 2] {
        if abort.load(Ordering::Relaxed) {
            return [Err(Failure::Interrupted), Err(Failure::Interrupted)];
        }
        let invalid = |e: quadctl_core::CoreError| Failure::Invalid(e.to_string());
        let pair = guarded("simulate", || {
            let (mut ca, mut cb) = match (self.controller(), other.controller()) {
                (Ok(ca), Ok(cb)) => (ca, cb),
                (a, b) => {
                    return [
                        a.map_err(invalid).and_then(|mut c| {
                            fly_recorded(&self.flight, &mut c, every, cfg, abort)
                        }),
                        b.map_err(invalid).and_then(|mut c| {
                            fly_recorded(&other.flight, &mut c, every, cfg, abort)
                        }),
                    ]
                }
            };
            let (a, b) = fly_recorded_pair(
                (&self.flight, &mut ca),
                (&other.flight, &mut cb),
                every,
                cfg,
                abort,
            );
            [a, b]
        });
        pair.unwrap_or_else(|_| [self.run(every, cfg, abort), other.run(every, cfg, abort)])
    }

    /// As [`run`](Self::run), keeping every `every`-th sample in `cols`, written by `S`; also
    /// returns the number of rows written.
    fn run_into<S: RowStore + Fence>(
        &self,
        every: u64,
        cols: Columns<'_>,
        cfg: MetricsConfig,
        abort: &AtomicBool,
    ) -> Result<(FlightOutput, usize), Failure> {
        let invalid = |e: quadctl_core::CoreError| Failure::Invalid(e.to_string());
        guarded("simulate", || {
            let mut c = self.controller().map_err(invalid)?;
            let samples =
                ColumnRecorder::<S>::with_stores(&self.flight, every, cols).map_err(|e| {
                    Failure::Internal(format!("recorded arrays of the wrong shape: {e:?}"))
                })?;
            let metrics = MetricsRecorder::new(&self.flight, cfg);
            let both = ColumnsAndMetrics { samples, metrics };
            let mut rec = (both, StopOnAbort(abort));
            let outcome = fly(&self.flight, &mut c, &mut rec);
            S::fence();
            let outcome = outcome.map_err(invalid)?;
            let output = FlightOutput {
                outcome,
                metrics: rec.0.metrics.finish(),
                recording: None,
            };
            Ok((output, rec.0.samples.len()))
        })
        .map_err(Failure::Internal)?
    }
}

/// Where each recorded field starts in [`RecordingMemory`]: on a 64-byte boundary after the
/// previous one.
const FIELD_ALIGN: usize = 64;

/// The memory of one flight's recorded arrays: a single allocation the core writes every
/// sample into while it flies, and which the numpy arrays `simulate` returns then view, so
/// that nothing is copied, moved or converted after the flight. It is freed when the last of
/// those arrays goes (it is their `base`).
///
/// One allocation rather than twelve (twelve separate arrays of 0.04 to 3.8 MB were each
/// mapped and unmapped anew), and once its arrays are gone it waits as the [`Spare`] for the
/// next recording: flight after flight, the same pages (no fresh-page faults). It is not
/// advised onto transparent huge pages: with them (THP `madvise`, defrag `madvise`), a
/// recording that stays alive while the next flight records was slower, not faster
/// (benches/README.md, round 2).
#[pyclass(frozen, module = "quadctl._core")]
struct RecordingMemory {
    ptr: std::ptr::NonNull<u8>,
    layout: std::alloc::Layout,
    /// Samples each field has room for.
    capacity: usize,
    /// Byte offset of each field, in the order of `FIELDS`.
    offsets: [usize; 12],
    /// Whether the memory is the [`Spare`] of an earlier recording (its pages mapped and
    /// written before), which the flight then writes with [`StreamingStores`].
    reused: bool,
}

// SAFETY: the memory is owned by this object alone; it is written only through the
// `Columns` of `columns` while no numpy array views it yet, and read through numpy arrays
// afterwards (numpy's own rules for shared memory apply then).
unsafe impl Send for RecordingMemory {}
unsafe impl Sync for RecordingMemory {}

impl Drop for RecordingMemory {
    fn drop(&mut self) {
        Spare::give_back(Block {
            ptr: self.ptr,
            layout: self.layout,
        });
    }
}

/// A block of memory from `std::alloc::alloc`, with the layout it was allocated with.
struct Block {
    ptr: std::ptr::NonNull<u8>,
    layout: std::alloc::Layout,
}

// SAFETY: a block is owned by whoever holds it (a `RecordingMemory`, or the spare slot).
unsafe impl Send for Block {}

impl Block {
    fn free(self) {
        // SAFETY: allocated by `std::alloc::alloc` with this layout, and owned.
        unsafe { std::alloc::dealloc(self.ptr.as_ptr(), self.layout) }
    }
}

/// The memory of the last recording whose arrays have all gone, kept for the next flight to
/// record into. Its pages are mapped already, so the next recording of at most its size takes
/// no fresh-page faults, whatever the system allocator does with a freed block of this size
/// (glibc's heuristics let some processes fault in 400 and others 1,800 pages a paper-4.1
/// flight). One block, of at most [`Spare::MAX_BYTES`].
struct Spare;

static SPARE: std::sync::Mutex<Option<Block>> = std::sync::Mutex::new(None);

impl Spare {
    /// Largest block kept (a 40 s flight at 1 kHz records 16.7 MB).
    const MAX_BYTES: usize = 128 << 20;

    /// The spare block for a recording of `layout`, taken out of the slot: if it has room and
    /// is at most four times the size (a small recording does not keep a large block alive).
    /// A spare that does not suit is freed, so that the memory check's count of what is free
    /// ([`bytes`](Self::bytes)) holds.
    fn take(layout: std::alloc::Layout) -> Option<Block> {
        let spare = SPARE.lock().unwrap_or_else(|e| e.into_inner()).take()?;
        let size = spare.layout.size();
        if size >= layout.size()
            && size / 4 <= layout.size()
            && spare.layout.align() == layout.align()
        {
            Some(spare)
        } else {
            spare.free();
            None
        }
    }

    /// The size of the spare block (0 if none): memory this process holds that the next
    /// recording reuses or frees before it allocates.
    fn bytes() -> usize {
        SPARE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
            .map_or(0, |b| b.layout.size())
    }

    /// Keep `block` as the spare (freeing the one it replaces), or free it if it is too large.
    fn give_back(block: Block) {
        if block.layout.size() > Self::MAX_BYTES {
            return block.free();
        }
        let old = SPARE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .replace(block);
        if let Some(old) = old {
            old.free();
        }
    }
}

/// A fence after a flight's last store, for stores that need one before other threads (and
/// numpy) read what they wrote.
trait Fence {
    fn fence() {}
}

impl Fence for CachedStores {}

/// Non-temporal stores (`movnti`, SSE2, so every x86-64): each value goes to memory through
/// the write-combining buffers, without the cache first reading the line it is about to
/// overwrite. For memory written before (the [`Spare`]) that halves the traffic of a
/// recording, which the memory bandwidth bounds (benches/README.md, round 4). Each streamed
/// field keeps a buffer open, so `ColumnRecorder` streams ten fields and writes the noise
/// column through the cache. Into fresh memory they gain nothing (the page fault has just put
/// the zeroed line in the cache), so fresh memory takes [`CachedStores`]. The values are the
/// same; elsewhere than on x86-64, ordinary stores.
#[derive(Debug, Clone, Copy)]
struct StreamingStores;

impl RowStore for StreamingStores {
    #[inline(always)]
    fn store<const N: usize>(dst: &mut [std::mem::MaybeUninit<f64>; N], src: &[f64; N]) {
        #[cfg(target_arch = "x86_64")]
        for (d, v) in dst.iter_mut().zip(src) {
            // SAFETY: `d` is a valid, aligned, exclusively borrowed f64 slot; SSE2 is part
            // of the x86-64 baseline.
            unsafe {
                std::arch::x86_64::_mm_stream_si64(d.as_mut_ptr().cast(), v.to_bits() as i64)
            };
        }
        #[cfg(not(target_arch = "x86_64"))]
        CachedStores::store(dst, src);
    }
}

impl Fence for StreamingStores {
    /// `sfence`: the non-temporal stores are ordered before whatever follows (the arrays
    /// handed to Python, possibly read on another thread).
    fn fence() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `sfence` has no preconditions (SSE, in the x86-64 baseline).
        unsafe {
            std::arch::x86_64::_mm_sfence()
        };
    }
}

/// Bytes per value of a recorded field.
fn value_bytes(field: &str) -> usize {
    if field == "flags" {
        1
    } else {
        8
    }
}

impl RecordingMemory {
    /// Memory for `capacity` samples, left uninitialised (zeroing it would touch every page
    /// once more; only rows the flight wrote are ever shown); an allocation the allocator
    /// refuses is a `ParameterError` naming the size.
    fn allocate(capacity: usize) -> PyResult<Self> {
        // The message of the core's own recorder, for the bytes the samples take.
        let refused =
            |bytes: u64| parameter_error(memory_message(&ReserveError { bytes }.to_string()));
        let sample_bytes =
            (capacity as u64).saturating_mul(TrajectoryRecorder::BYTES_PER_SAMPLE as u64);
        let mut offsets = [0; 12];
        let mut total: usize = 0;
        for (i, &(field, width)) in FIELDS.iter().enumerate() {
            offsets[i] = total;
            let bytes = capacity
                .checked_mul(width * value_bytes(field))
                .and_then(|b| b.checked_next_multiple_of(FIELD_ALIGN))
                .ok_or_else(|| refused(u64::MAX))?;
            total = total.checked_add(bytes).ok_or_else(|| refused(u64::MAX))?;
        }
        let layout = std::alloc::Layout::from_size_align(total.max(FIELD_ALIGN), FIELD_ALIGN)
            .map_err(|_| refused(sample_bytes))?;
        let (Block { ptr, layout }, reused) = match Spare::take(layout) {
            Some(block) => (block, true),
            None => {
                // SAFETY: `layout` has a non-zero size.
                let ptr = unsafe { std::alloc::alloc(layout) };
                let ptr = std::ptr::NonNull::new(ptr).ok_or_else(|| refused(sample_bytes))?;
                (Block { ptr, layout }, false)
            }
        };
        Ok(Self {
            ptr,
            layout,
            capacity,
            offsets,
            reused,
        })
    }

    /// The fields as the slices a `ColumnRecorder` writes into; without `noise` the noise
    /// column is filled with zeros here (one `memset`) and left out of them.
    ///
    /// SAFETY: call it once, before any numpy array views the memory, and let the slices go
    /// before [`arrays`](Self::arrays) is called.
    unsafe fn columns(&self, noise: bool) -> Columns<'_> {
        let n = self.capacity;
        let f64s = |i: usize| {
            // SAFETY: field `i` starts 64-byte aligned inside the allocation and has room
            // for `width * n` values that no other slice overlaps (`MaybeUninit`: not yet
            // initialised).
            unsafe {
                let p = self.ptr.as_ptr().add(self.offsets[i]).cast();
                std::slice::from_raw_parts_mut(p, FIELDS[i].1 * n)
            }
        };
        Columns {
            t: f64s(0),
            state: f64s(1),
            reference: f64s(2),
            control: f64s(3),
            f_hat: f64s(4),
            w_norm: f64s(5),
            attitude_command: f64s(6),
            eta_r_dd: f64s(7),
            // SAFETY: as above, `n` bytes.
            flags: unsafe {
                std::slice::from_raw_parts_mut(self.ptr.as_ptr().add(self.offsets[8]).cast(), n)
            },
            noise: match noise {
                true => Some(f64s(9)),
                false => {
                    let column = f64s(9);
                    column.fill(std::mem::MaybeUninit::new(0.0));
                    None
                }
            },
            rotor_commands: f64s(10),
            rotor_speeds: f64s(11),
        }
    }

    /// Put the first `rows` rows of each field into `d` under its name, as numpy arrays
    /// (`(rows, width)`, or `(rows,)` for width 1) whose base is this memory. `rows` must be
    /// what the `ColumnRecorder` wrote (those rows are initialised).
    fn arrays(this: Bound<'_, Self>, d: &Bound<'_, PyDict>, rows: usize) -> PyResult<()> {
        let m = this.get();
        let rows = rows.min(m.capacity);
        for (i, &(field, width)) in FIELDS.iter().enumerate() {
            // SAFETY: the first `rows * width` values of field `i` are written and lie inside
            // the allocation, which lives as long as `this`, the arrays' base; nothing
            // reallocates it.
            let array = unsafe {
                let p = m.ptr.as_ptr().add(m.offsets[i]);
                if field == "flags" {
                    let v = ArrayView1::from_shape_ptr(rows, p.cast_const());
                    PyArray1::borrow_from_array(&v, this.clone().into_any()).into_any()
                } else if width == 1 {
                    let v = ArrayView1::from_shape_ptr(rows, p.cast::<f64>().cast_const());
                    PyArray1::borrow_from_array(&v, this.clone().into_any()).into_any()
                } else {
                    let v = ArrayView2::from_shape_ptr((rows, width), p.cast::<f64>().cast_const());
                    PyArray2::borrow_from_array(&v, this.clone().into_any()).into_any()
                }
            };
            d.set_item(field, array)?;
        }
        Ok(())
    }
}

/// What a flight of `fly_recorded` records into: every `every`-th sample (none when metrics
/// only), the full-rate metrics, and the abort flag it stops on.
struct JobRecorder<'a> {
    samples: Option<TrajectoryRecorder>,
    metrics: MetricsRecorder,
    stop: StopOnAbort<'a>,
}

impl<'a> JobRecorder<'a> {
    fn new(
        flight: &Flight,
        every: Option<u64>,
        cfg: MetricsConfig,
        abort: &'a AtomicBool,
    ) -> Result<Self, Failure> {
        let samples = every
            .map(|k| TrajectoryRecorder::try_new(flight, k))
            .transpose()
            .map_err(|e| Failure::Memory(memory_message(&e.to_string())))?;
        Ok(Self {
            samples,
            metrics: MetricsRecorder::new(flight, cfg),
            stop: StopOnAbort(abort),
        })
    }

    /// The flight's output, given how it ended.
    fn output(
        self,
        outcome: Result<Outcome, quadctl_core::CoreError>,
    ) -> Result<FlightOutput, Failure> {
        let outcome = outcome.map_err(|e| Failure::Invalid(e.to_string()))?;
        Ok(FlightOutput {
            outcome,
            metrics: self.metrics.finish(),
            recording: self.samples,
        })
    }
}

impl Recorder for JobRecorder<'_> {
    #[inline]
    fn record(&mut self, sample: &Sample<'_>) {
        if let Some(samples) = &mut self.samples {
            samples.record(sample);
        }
        self.metrics.record(sample);
    }

    #[inline]
    fn keep_going(&self) -> bool {
        self.stop.keep_going()
    }
}

/// Fly `flight` with `controller`, keeping every `every`-th sample (`None`: metrics only) and
/// the full-rate metrics; the flight stops early once `abort` is set. Any controller: the
/// shipped ones and a Python object (`crate::python_controller`) fly through the same loop,
/// recorders and metrics.
pub(crate) fn fly_recorded<C: Controller>(
    flight: &Flight,
    controller: &mut C,
    every: Option<u64>,
    cfg: MetricsConfig,
    abort: &AtomicBool,
) -> Result<FlightOutput, Failure> {
    let mut rec = JobRecorder::new(flight, every, cfg, abort)?;
    let outcome = fly(flight, controller, &mut rec);
    rec.output(outcome)
}

/// Two flights as [`fly_recorded`] flies each, side by side on this thread
/// (`closed_loop::fly_pair`): the same outputs, bit for bit.
fn fly_recorded_pair<C: Controller>(
    (flight_a, controller_a): (&Flight, &mut C),
    (flight_b, controller_b): (&Flight, &mut C),
    every: Option<u64>,
    cfg: MetricsConfig,
    abort: &AtomicBool,
) -> (Result<FlightOutput, Failure>, Result<FlightOutput, Failure>) {
    let recorders = (
        JobRecorder::new(flight_a, every, cfg, abort),
        JobRecorder::new(flight_b, every, cfg, abort),
    );
    let (mut ra, mut rb) = match recorders {
        (Ok(ra), Ok(rb)) => (ra, rb),
        // A recording that cannot be reserved fails its own flight only.
        (ra, rb) => {
            return (
                ra.and_then(|mut r| {
                    let outcome = fly(flight_a, controller_a, &mut r);
                    r.output(outcome)
                }),
                rb.and_then(|mut r| {
                    let outcome = fly(flight_b, controller_b, &mut r);
                    r.output(outcome)
                }),
            );
        }
    };
    let (oa, ob) = fly_pair(
        (flight_a, controller_a, &mut ra),
        (flight_b, controller_b, &mut rb),
    );
    (ra.output(oa), rb.output(ob))
}

fn memory_message(what: &str) -> String {
    format!("{what} of this flight; record=k (every k-th sample) or record=\"metrics\" keeps less")
}

fn array2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = v.len() / cols;
    Ok(PyArray1::from_vec(py, v).reshape([rows, cols])?.into_any())
}

fn put_summary(
    d: &Bound<'_, PyDict>,
    prefix: &str,
    suffix: &str,
    s: &ErrorSummary,
) -> PyResult<()> {
    d.set_item(format!("{prefix}_rms{suffix}"), s.rms.to_vec())?;
    d.set_item(format!("{prefix}_rms{suffix}_total"), s.rms_total)?;
    d.set_item(format!("{prefix}_max{suffix}"), s.max.to_vec())?;
    d.set_item(format!("{prefix}_max{suffix}_total"), s.max_total)?;
    Ok(())
}

/// The metrics with the keys and conventions of `quadctl.metrics.compute_metrics`.
fn metrics_dict<'py>(
    py: Python<'py>,
    m: &FlightMetrics,
    flight: &Flight,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    put_summary(&d, "pos", "", &m.pos)?;
    put_summary(&d, "att", "", &m.att)?;
    put_summary(&d, "pos", "_after_transient", &m.pos_after_transient)?;
    put_summary(&d, "att", "_after_transient", &m.att_after_transient)?;
    d.set_item("pos_iae", m.pos_iae.to_vec())?;
    d.set_item("pos_ise", m.pos_ise.to_vec())?;
    d.set_item("att_iae", m.att_iae.to_vec())?;
    d.set_item("att_ise", m.att_ise.to_vec())?;
    d.set_item("steady_state_pos", m.steady_state_pos.to_vec())?;
    d.set_item("steady_state_pos_total", m.steady_state_pos_total)?;
    d.set_item("steady_state_att", m.steady_state_att.to_vec())?;
    d.set_item("steady_state_att_total", m.steady_state_att_total)?;
    d.set_item("final_pos_error", m.final_pos_error)?;
    d.set_item("final_att_error", m.final_att_error)?;
    // Onsets sorted by time, ties in channel order, as the numpy definition does.
    let dist = &flight.disturbances;
    let mut order: Vec<usize> = (0..6).filter(|&c| dist.magnitude[c] != 0.0).collect();
    order.sort_by(|&a, &b| dist.onset[a].total_cmp(&dist.onset[b]).then(a.cmp(&b)));
    let recovery = PyList::empty(py);
    for c in order {
        let item = PyDict::new(py);
        item.set_item("channel", CHANNELS[c])?;
        item.set_item("onset", dist.onset[c])?;
        let r = m.recovery[c];
        if r.is_infinite() {
            item.set_item("recovery_time", py.None())?;
        } else {
            item.set_item("recovery_time", r)?;
        }
        recovery.append(item)?;
    }
    d.set_item("recovery", recovery)?;
    d.set_item("control_effort", m.control_effort.to_vec())?;
    d.set_item("chattering", m.chattering.to_vec())?;
    d.set_item("rotor_speed_max", m.rotor_speed_max)?;
    d.set_item("rotor_infeasible_share", m.rotor_infeasible_share)?;
    d.set_item("rotor_negative_share", m.rotor_negative_share)?;
    d.set_item("rotor_over_limit_share", m.rotor_over_limit_share)?;
    d.set_item("rotor_at_min_share", m.rotor_at_min_share.to_vec())?;
    d.set_item("rotor_at_max_share", m.rotor_at_max_share.to_vec())?;
    Ok(d)
}

/// The flight as the dictionary `quadctl.simulate` expects.
pub(crate) fn output_dict<'py>(
    py: Python<'py>,
    flight: &Flight,
    result: Result<FlightOutput, Failure>,
) -> PyResult<Bound<'py, PyDict>> {
    let out = match result {
        Ok(out) => out,
        Err(failure) => return failure_dict(py, &failure),
    };
    let d = PyDict::new(py);
    if let Some(rec) = out.recording {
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
        d.set_item("rotor_commands", array2(py, rec.rotor_commands, 4)?)?;
        d.set_item("rotor_speeds", array2(py, rec.rotor_speeds, 4)?)?;
    }
    let status = match out.outcome.status {
        Status::Completed => "completed",
        Status::Diverged => "diverged",
        Status::Faulted => "faulted",
        Status::Interrupted => "interrupted",
    };
    d.set_item("status", status)?;
    d.set_item("t_end", out.outcome.t_end)?;
    d.set_item("samples", out.outcome.samples)?;
    d.set_item("message", describe(&out.outcome))?;
    d.set_item("metrics", metrics_dict(py, &out.metrics, flight)?)?;
    Ok(d)
}

/// The row of a flight that gave no output: its status and why.
fn failure_dict<'py>(py: Python<'py>, failure: &Failure) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", failure.status())?;
    d.set_item("t_end", f64::NAN)?;
    d.set_item("message", failure.message())?;
    Ok(d)
}

pub(crate) fn metrics_config(cfg: Option<&Bound<'_, PyDict>>) -> PyResult<MetricsConfig> {
    let Some(cfg) = cfg else {
        return Ok(MetricsConfig::default());
    };
    let c = "metrics";
    let cfg = MetricsConfig {
        final_window: convert::get(cfg, c, "final_window")?,
        recovery_band: convert::get(cfg, c, "recovery_band")?,
        transient: convert::get(cfg, c, "transient")?,
    };
    if !(cfg.final_window >= 0.0 && cfg.recovery_band >= 0.0 && cfg.transient.is_finite()) {
        return Err(parameter_error(
            "metrics.final_window and metrics.recovery_band must be >= 0, metrics.transient finite",
        ));
    }
    Ok(cfg)
}

pub(crate) fn every(record_every: Option<i64>) -> PyResult<Option<u64>> {
    match record_every {
        None => Ok(None),
        Some(k) if k >= 1 => Ok(Some(k as u64)),
        Some(k) => Err(parameter_error(format!(
            "record_every must be >= 1 or None, got {k}"
        ))),
    }
}

/// Flights of at most this many RK4 steps run without the interrupt machinery: they end
/// soon enough that a Ctrl-C can wait for them, and the 40 s `paper-4.1` is one of them.
const SHORT_FLIGHT_PERIODS: u64 = 50_000;

/// Check a flight as `simulate` would before it flies (the flight, its controller options,
/// the gains against the vehicle and the rates, the controller's outputs), flying nothing:
/// the reference backend asks it, so that both backends refuse the same flights by the same
/// fields.
#[pyfunction]
pub fn validate_job(
    flight: &Bound<'_, PyDict>,
    gains: &Bound<'_, PyDict>,
    controller: &str,
) -> PyResult<()> {
    Job::parse(flight, gains, controller).map(|_| ())
}

/// Fly `flight` with `controller`, keeping every `record_every`-th sample (`None`: metrics
/// only). Returns a dict of arrays, the outcome and the full-rate metrics.
#[pyfunction]
#[pyo3(signature = (flight, gains, controller, record_every=Some(1), metrics=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    flight: &Bound<'py, PyDict>,
    gains: &Bound<'py, PyDict>,
    controller: &str,
    record_every: Option<i64>,
    metrics: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let job = Job::parse(flight, gains, controller)?;
    let every = every(record_every)?;
    let cfg = metrics_config(metrics)?;
    let abort = AtomicBool::new(false);
    // A short flight returns before a Ctrl-C would need it to stop (the signal is then handled
    // as soon as it does): it runs on this thread, without a helper thread to spawn.
    let periods = job
        .flight
        .steps()
        .saturating_mul(job.flight.substeps as u64);
    let short = periods <= SHORT_FLIGHT_PERIODS;
    let Some(k) = every else {
        let output = if short {
            py.detach(|| job.run(None, cfg, &abort))
        } else {
            run_interruptible(py, &abort, || job.run(None, cfg, &abort))?
        };
        return match output {
            Ok(out) => output_dict(py, &job.flight, Ok(out)),
            Err(failure) => Err(failure.into_err()),
        };
    };
    let capacity = ColumnRecorder::capacity_for(&job.flight, k);
    let too_big = ReserveError { bytes: u64::MAX }.to_string();
    let capacity =
        usize::try_from(capacity).map_err(|_| parameter_error(memory_message(&too_big)))?;
    let memory = RecordingMemory::allocate(capacity)?;
    // SAFETY: no array views the memory before `arrays`, after the flight.
    let cols = unsafe { memory.columns(job.flight.disturbances.noise.is_some()) };
    let reused = memory.reused;
    let run = || match reused {
        true => job.run_into::<StreamingStores>(k, cols, cfg, &abort),
        false => job.run_into::<CachedStores>(k, cols, cfg, &abort),
    };
    let output = if short {
        py.detach(run)
    } else {
        run_interruptible(py, &abort, run)?
    };
    match output {
        Ok((out, rows)) => {
            let d = output_dict(py, &job.flight, Ok(out))?;
            RecordingMemory::arrays(Bound::new(py, memory)?, &d, rows)?;
            Ok(d)
        }
        Err(failure) => Err(failure.into_err()),
    }
}

/// Bytes of recording memory this process keeps for the next `simulate` (the [`Spare`]): the
/// memory check counts them as available.
#[pyfunction]
pub fn spare_recording_bytes() -> usize {
    Spare::bytes()
}

/// The chunking rule of a batch: how many of its `flights` fly two a task (the first
/// `2 * pairs`; the rest one a task) on `workers` threads. Pairs are the cheaper way to fly
/// two flights on one thread, but a worker without a task idles: so as many pairs as leave at
/// least one task a worker (`flights - pairs >= workers`), and none when there are no more
/// flights than workers. 32 flights on 2 workers: 16 pairs, 8 a worker; 96 on 64: 32 pairs
/// and 32 single flights, one task a worker, where 96 single flights would take two rounds.
fn pairs_for(flights: usize, workers: usize) -> usize {
    if flights <= workers {
        0
    } else {
        (flights / 2).min(flights - workers)
    }
}

/// Fly many `(flight, gains, controller)` jobs on `workers` threads with the GIL released.
/// A job whose configuration the core refuses gets a row with `status = "invalid"` and the
/// reason; a flight that fails inside the core a row with `status = "error"`.
#[pyfunction]
#[pyo3(signature = (jobs, record_every=None, workers=1, metrics=None))]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyList>,
    record_every: Option<i64>,
    workers: usize,
    metrics: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    rules::check_workers(workers)?;
    let every = every(record_every)?;
    let cfg = metrics_config(metrics)?;
    let mut parsed = Vec::with_capacity(jobs.len());
    for (i, item) in jobs.iter().enumerate() {
        let tuple = item.cast_into::<PyTuple>().map_err(|_| {
            parameter_error(format!(
                "jobs[{i}] must be a (flight, gains, controller) tuple"
            ))
        })?;
        if tuple.len() != 3 {
            return Err(parameter_error(format!(
                "jobs[{i}] must be a (flight, gains, controller) tuple"
            )));
        }
        let flight = tuple
            .get_item(0)?
            .cast_into::<PyDict>()
            .map_err(|_| parameter_error(format!("jobs[{i}].flight must be a dict")))?;
        let gains = tuple
            .get_item(1)?
            .cast_into::<PyDict>()
            .map_err(|_| parameter_error(format!("jobs[{i}].gains must be a dict")))?;
        let controller: String = tuple.get_item(2)?.extract()?;
        parsed.push(Job::parse(&flight, &gains, &controller).map_err(|e| e.value(py).to_string()));
    }
    let abort = AtomicBool::new(false);
    let results: Vec<Result<FlightOutput, Failure>> = run_interruptible(py, &abort, || {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .build()
            .map_err(|e| e.to_string())?;
        // Two jobs a task, flown side by side (`Job::run_pair`): each flight's results are
        // those it has alone, whatever the pairing and the number of threads.
        let one = |job: &Result<Job, String>| match job {
            Ok(job) => job.run(every, cfg, &abort),
            Err(message) => Err(Failure::Invalid(message.clone())),
        };
        let pairs = pairs_for(parsed.len(), workers);
        let (paired, alone) = parsed.split_at(2 * pairs);
        Ok::<_, String>(pool.install(|| {
            let tasks: Vec<Vec<Result<FlightOutput, Failure>>> = (0..pairs + alone.len())
                .into_par_iter()
                .map(|task| match paired.get(2 * task..2 * task + 2) {
                    Some([Ok(a), Ok(b)]) => a.run_pair(b, every, cfg, &abort).into(),
                    Some(chunk) => chunk.iter().map(one).collect(),
                    None => vec![one(&alone[task - pairs])],
                })
                .collect();
            tasks.into_iter().flatten().collect::<Vec<_>>()
        }))
    })?
    .map_err(internal_error)?;
    let out = PyList::empty(py);
    for (job, result) in parsed.iter().zip(results) {
        out.append(match (result, job) {
            (Err(failure), _) => failure_dict(py, &failure)?,
            (Ok(output), Ok(job)) => output_dict(py, &job.flight, Ok(output))?,
            (Ok(_), Err(message)) => failure_dict(py, &Failure::Invalid(message.clone()))?,
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::pairs_for;

    #[test]
    fn the_chunking_rule_pairs_flights_while_every_worker_keeps_a_task() {
        for (flights, workers, pairs) in [
            (0, 1, 0),
            (1, 1, 0),
            (2, 1, 1),
            (3, 1, 1),
            (2, 2, 0),
            (3, 2, 1),
            (4, 2, 2),
            (5, 2, 2),
            (32, 2, 16),
            (32, 64, 0),
            (96, 64, 32),
            (128, 64, 64),
            (1000, 64, 500),
        ] {
            let p = pairs_for(flights, workers);
            assert_eq!(p, pairs, "{flights} flights on {workers} workers");
            let tasks = flights - p;
            assert!(tasks >= workers.min(flights), "a worker without a task");
            assert!(2 * p <= flights);
        }
    }
}
