//! Recorders that keep a flight in memory (`std` only): the whole trajectory, or every k-th
//! sample, as flat row-major arrays ready to hand to numpy without copying, either in vectors
//! of their own ([`TrajectoryRecorder`]) or in memory the caller provides ([`ColumnRecorder`],
//! e.g. the numpy arrays a Python flight returns, so that nothing is copied or moved after the
//! flight).

use core::marker::PhantomData;
use core::mem::MaybeUninit;

use crate::closed_loop::{Flight, Recorder, Sample};
use crate::metrics::MetricsRecorder;
use crate::mixer::Layout;
use crate::params::QuadParams;
use crate::plant::rotors::{demanded_squared_speeds, signed_speeds};

/// The recorded fields and their widths (values per sample), in the order of
/// [`Columns`] and of [`TrajectoryRecorder`]'s vectors; `flags` is one byte per sample.
pub const FIELDS: [(&str, usize); 12] = [
    ("t", 1),
    ("state", 12),
    ("reference", 12),
    ("control", 4),
    ("f_hat", 3),
    ("w_norm", 1),
    ("attitude_command", 2),
    ("eta_r_dd", 3),
    ("flags", 1),
    ("noise", 6),
    ("rotor_commands", 4),
    ("rotor_speeds", 4),
];

/// The rotor speed commands and speeds of a sample (rad/s): the rotors' own on a plant that
/// has them; on the ideal plant both are the signed speeds the command needs at the
/// vehicle's attitude (`+` layout).
#[inline]
fn rotor_row(s: &Sample<'_>, params: &QuadParams) -> ([f64; 4], [f64; 4]) {
    match &s.rotors {
        Some(r) => (r.commands, r.speeds),
        None => {
            let w = demanded_squared_speeds(Layout::Plus, &s.control, s.trig, params);
            let speeds = signed_speeds(&w);
            (speeds, speeds)
        }
    }
}

/// Keeps every `every`-th sample (`k % every == 0`) of a flight.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryRecorder {
    every: u64,
    pub t: Vec<f64>,
    /// `n x 12`, row-major.
    pub state: Vec<f64>,
    /// `n x 12`, row-major, `[xi_r, eta_r, xi_r_d, eta_r_d]`.
    pub reference: Vec<f64>,
    /// `n x 4`.
    pub control: Vec<f64>,
    /// `n x 3`.
    pub f_hat: Vec<f64>,
    pub w_norm: Vec<f64>,
    /// `n x 2`.
    pub attitude_command: Vec<f64>,
    /// `n x 3`.
    pub eta_r_dd: Vec<f64>,
    pub flags: Vec<u8>,
    /// `n x 6`.
    pub noise: Vec<f64>,
    /// `n x 4`: rotor speed commands (rad/s); on the ideal plant the signed speeds the
    /// command needs (negative: a negative squared speed).
    pub rotor_commands: Vec<f64>,
    /// `n x 4`: rotor speeds (rad/s); on the ideal plant equal to `rotor_commands`.
    pub rotor_speeds: Vec<f64>,
    /// The vehicle, for the ideal plant's rotor speeds.
    params: QuadParams,
}

impl TrajectoryRecorder {
    /// A recorder for `flight` keeping every `every`-th sample; memory for the whole flight
    /// is reserved up front.
    pub fn new(flight: &Flight, every: u64) -> Self {
        let every = every.max(1);
        let n = (flight.steps() / every + 1) as usize;
        Self {
            params: flight.params,
            rotor_commands: Vec::with_capacity(4 * n),
            rotor_speeds: Vec::with_capacity(4 * n),
            every,
            t: Vec::with_capacity(n),
            state: Vec::with_capacity(12 * n),
            reference: Vec::with_capacity(12 * n),
            control: Vec::with_capacity(4 * n),
            f_hat: Vec::with_capacity(3 * n),
            w_norm: Vec::with_capacity(n),
            attitude_command: Vec::with_capacity(2 * n),
            eta_r_dd: Vec::with_capacity(3 * n),
            flags: Vec::with_capacity(n),
            noise: Vec::with_capacity(6 * n),
        }
    }

    /// As [`new`](Self::new), but a reservation the allocator refuses is an error instead of
    /// an abort: nothing stays allocated and the error names the bytes asked for.
    pub fn try_new(flight: &Flight, every: u64) -> Result<Self, ReserveError> {
        let steps = flight.steps();
        let every = every.max(1);
        let too_big = ReserveError { bytes: u64::MAX };
        let n = usize::try_from(steps / every + 1).map_err(|_| too_big)?;
        let bytes = n.checked_mul(Self::BYTES_PER_SAMPLE).ok_or(too_big)?;
        let failed = |_| ReserveError {
            bytes: bytes as u64,
        };
        let mut r = Self {
            every,
            params: flight.params,
            ..Self::default()
        };
        // `bytes` did not overflow, so neither does any `width * n` below.
        r.t.try_reserve_exact(n).map_err(failed)?;
        r.state.try_reserve_exact(12 * n).map_err(failed)?;
        r.reference.try_reserve_exact(12 * n).map_err(failed)?;
        r.control.try_reserve_exact(4 * n).map_err(failed)?;
        r.f_hat.try_reserve_exact(3 * n).map_err(failed)?;
        r.w_norm.try_reserve_exact(n).map_err(failed)?;
        r.attitude_command
            .try_reserve_exact(2 * n)
            .map_err(failed)?;
        r.eta_r_dd.try_reserve_exact(3 * n).map_err(failed)?;
        r.flags.try_reserve_exact(n).map_err(failed)?;
        r.noise.try_reserve_exact(6 * n).map_err(failed)?;
        r.rotor_commands.try_reserve_exact(4 * n).map_err(failed)?;
        r.rotor_speeds.try_reserve_exact(4 * n).map_err(failed)?;
        Ok(r)
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Bytes kept per recorded sample.
    pub const BYTES_PER_SAMPLE: usize = 8 * (1 + 12 + 12 + 4 + 3 + 1 + 2 + 3 + 6 + 4 + 4) + 1;
}

/// The memory of a recorder could not be reserved: `bytes` were asked for (`u64::MAX`: more
/// than the address space).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReserveError {
    pub bytes: u64,
}

impl core::fmt::Display for ReserveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.bytes == u64::MAX {
            write!(f, "the recorded arrays would not fit in the address space")
        } else {
            write!(
                f,
                "could not reserve {:.2} GB for the recorded arrays",
                self.bytes as f64 / 1e9
            )
        }
    }
}

impl std::error::Error for ReserveError {}

impl Recorder for TrajectoryRecorder {
    fn record(&mut self, s: &Sample<'_>) {
        if !s.k.is_multiple_of(self.every) {
            return;
        }
        let d = s.diagnostics;
        self.t.push(s.t);
        self.state.extend_from_slice(s.state.as_slice());
        self.reference.extend_from_slice(&s.reference);
        self.control.extend_from_slice(&s.control);
        self.f_hat.extend_from_slice(d.f_hat.as_slice());
        self.w_norm.push(d.w_norm);
        self.attitude_command.extend_from_slice(&d.attitude_command);
        self.eta_r_dd.extend_from_slice(d.eta_r_dd.as_slice());
        self.flags.push(d.flags);
        self.noise.extend_from_slice(&s.noise);
        let (commands, speeds) = rotor_row(s, &self.params);
        self.rotor_commands.extend_from_slice(&commands);
        self.rotor_speeds.extend_from_slice(&speeds);
    }
}

/// The arrays a [`ColumnRecorder`] writes into, in the layout of [`FIELDS`]: each holds
/// `width * capacity` values (row-major), `capacity` being the length of `t`. The memory may
/// be uninitialised (fresh pages are then first touched by the flight's own writes, once):
/// the first [`ColumnRecorder::len`] rows of every array are written, the rest left alone.
#[derive(Debug)]
pub struct Columns<'a> {
    pub t: &'a mut [MaybeUninit<f64>],
    pub state: &'a mut [MaybeUninit<f64>],
    pub reference: &'a mut [MaybeUninit<f64>],
    pub control: &'a mut [MaybeUninit<f64>],
    pub f_hat: &'a mut [MaybeUninit<f64>],
    pub w_norm: &'a mut [MaybeUninit<f64>],
    pub attitude_command: &'a mut [MaybeUninit<f64>],
    pub eta_r_dd: &'a mut [MaybeUninit<f64>],
    pub flags: &'a mut [MaybeUninit<u8>],
    /// `None` for a flight without disturbance noise ([`Disturbances::noise`] is `None`),
    /// whose noise column is all zeros: the recorder then leaves it alone, and the caller
    /// fills it with zeros itself (one `memset`, rather than one more stream of stores
    /// interleaved with the flight's own work).
    ///
    /// [`Disturbances::noise`]: crate::disturbance::Disturbances::noise
    pub noise: Option<&'a mut [MaybeUninit<f64>]>,
    pub rotor_commands: &'a mut [MaybeUninit<f64>],
    pub rotor_speeds: &'a mut [MaybeUninit<f64>],
}

impl Columns<'_> {
    /// Samples each array has room for.
    pub fn capacity(&self) -> usize {
        self.t.len()
    }

    /// The lengths of the arrays, in the order of [`FIELDS`] (`None` for a noise column left
    /// out).
    fn lengths(&self) -> [Option<usize>; 12] {
        [
            Some(self.t.len()),
            Some(self.state.len()),
            Some(self.reference.len()),
            Some(self.control.len()),
            Some(self.f_hat.len()),
            Some(self.w_norm.len()),
            Some(self.attitude_command.len()),
            Some(self.eta_r_dd.len()),
            Some(self.flags.len()),
            self.noise.as_ref().map(|n| n.len()),
            Some(self.rotor_commands.len()),
            Some(self.rotor_speeds.len()),
        ]
    }
}

/// The arrays given to [`ColumnRecorder::new`] do not have the widths of [`FIELDS`] for one
/// common number of samples: `field` has `len` values (a noise column left out of a flight
/// with noise has 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShapeError {
    pub field: &'static str,
    pub len: usize,
}

/// How a [`ColumnRecorder`] writes the values of a row into its arrays. The values are the
/// same whichever way; only the path to memory differs.
pub trait RowStore {
    /// `*dst = src`.
    fn store<const N: usize>(dst: &mut [MaybeUninit<f64>; N], src: &[f64; N]);
}

/// Ordinary stores, through the cache: the default, and the right one for memory that is
/// fresh (its first write faults the page in, and the cache keeps the line it zeroed).
#[derive(Debug, Clone, Copy, Default)]
pub struct CachedStores;

impl RowStore for CachedStores {
    #[inline(always)]
    fn store<const N: usize>(dst: &mut [MaybeUninit<f64>; N], src: &[f64; N]) {
        // One array store (a block copy), not N element writes.
        *dst = src.map(MaybeUninit::new);
    }
}

/// Keeps every `every`-th sample (`k % every == 0`) of a flight, as [`TrajectoryRecorder`]
/// does, bit for bit, but in arrays its caller owns: row `i` of each array is the `i`-th kept
/// sample, and [`len`](Self::len) rows are written. Samples beyond the arrays' capacity are
/// not kept (a flight of `steps` periods keeps `steps / every + 1`). `S` is how the rows
/// reach memory ([`CachedStores`] unless the caller brings its own, e.g. non-temporal
/// stores for memory it reuses: the bindings do).
#[derive(Debug)]
pub struct ColumnRecorder<'a, S = CachedStores> {
    every: u64,
    len: usize,
    cols: Columns<'a>,
    params: QuadParams,
    stores: PhantomData<S>,
}

impl<'a> ColumnRecorder<'a> {
    /// A recorder for `flight` keeping every `every`-th sample in `cols`, with ordinary stores.
    pub fn new(flight: &Flight, every: u64, cols: Columns<'a>) -> Result<Self, ShapeError> {
        Self::with_stores(flight, every, cols)
    }

    /// Samples needed for every `every`-th sample of `flight`.
    pub fn capacity_for(flight: &Flight, every: u64) -> u64 {
        flight.steps() / every.max(1) + 1
    }
}

impl<'a, S: RowStore> ColumnRecorder<'a, S> {
    /// A recorder for `flight` keeping every `every`-th sample in `cols`, its rows written
    /// by `S`.
    pub fn with_stores(flight: &Flight, every: u64, cols: Columns<'a>) -> Result<Self, ShapeError> {
        let n = cols.capacity();
        for ((field, width), len) in FIELDS.iter().zip(cols.lengths()) {
            match len {
                Some(len) if len != width * n => return Err(ShapeError { field, len }),
                None if flight.disturbances.noise.is_some() => {
                    return Err(ShapeError { field, len: 0 })
                }
                _ => {}
            }
        }
        Ok(Self {
            every: every.max(1),
            len: 0,
            cols,
            params: flight.params,
            stores: PhantomData,
        })
    }

    /// Number of rows written.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// `dst[i * N .. (i + 1) * N] = src`, by `S`.
#[inline(always)]
fn put<S: RowStore, const N: usize>(dst: &mut [MaybeUninit<f64>], i: usize, src: &[f64; N]) {
    let row: &mut [MaybeUninit<f64>; N] = (&mut dst[i * N..(i + 1) * N]).try_into().unwrap();
    S::store(row, src);
}

impl<S: RowStore> ColumnRecorder<'_, S> {
    /// Whether sample `s` is one to keep and there is room for it.
    #[inline]
    fn keeps(&self, s: &Sample<'_>) -> bool {
        s.k.is_multiple_of(self.every) && self.len < self.cols.capacity()
    }

    /// Write sample `s` with its rotor speed commands and speeds as the next row.
    #[inline]
    fn write(&mut self, s: &Sample<'_>, commands: &[f64; 4], speeds: &[f64; 4]) {
        let (i, c, d) = (self.len, &mut self.cols, s.diagnostics);
        let state: &[f64; 12] = s.state.as_slice().try_into().unwrap();
        let f_hat: &[f64; 3] = d.f_hat.as_slice().try_into().unwrap();
        let eta_r_dd: &[f64; 3] = d.eta_r_dd.as_slice().try_into().unwrap();
        put::<S, 1>(c.t, i, &[s.t]);
        put::<S, 12>(c.state, i, state);
        put::<S, 12>(c.reference, i, &s.reference);
        put::<S, 4>(c.control, i, &s.control);
        put::<S, 3>(c.f_hat, i, f_hat);
        put::<S, 1>(c.w_norm, i, &[d.w_norm]);
        put::<S, 2>(c.attitude_command, i, &d.attitude_command);
        put::<S, 3>(c.eta_r_dd, i, eta_r_dd);
        c.flags[i].write(d.flags);
        // Through the cache whatever `S` is: a store that streams each field to memory
        // through a write-combining buffer of its own has ten fields here, about as many
        // buffers as a processor has; with more streams than buffers, buffers are written out
        // before their lines are full (streaming this one too was slower: benches/README.md,
        // round 4).
        if let Some(noise) = c.noise.as_deref_mut() {
            put::<CachedStores, 6>(noise, i, &s.noise);
        }
        put::<S, 4>(c.rotor_commands, i, commands);
        put::<S, 4>(c.rotor_speeds, i, speeds);
        self.len += 1;
    }
}

impl<S: RowStore> Recorder for ColumnRecorder<'_, S> {
    fn record(&mut self, s: &Sample<'_>) {
        if self.keeps(s) {
            let (commands, speeds) = rotor_row(s, &self.params);
            self.write(s, &commands, &speeds);
        }
    }
}

/// A [`ColumnRecorder`] and the [`MetricsRecorder`] of the same flight: on the ideal plant
/// both need the squared rotor speeds the command asks for, computed here once a sample.
/// Records exactly what the two record apart.
#[derive(Debug)]
pub struct ColumnsAndMetrics<'a, S = CachedStores> {
    pub samples: ColumnRecorder<'a, S>,
    pub metrics: MetricsRecorder,
}

impl<S: RowStore> Recorder for ColumnsAndMetrics<'_, S> {
    fn record(&mut self, s: &Sample<'_>) {
        // The ideal plant's recorded speeds are those of the `+` layout, the metrics' layout
        // without actuators; otherwise each computes what it needs.
        if s.rotors.is_some() || self.metrics.layout() != Layout::Plus {
            self.metrics.record(s);
            self.samples.record(s);
            return;
        }
        let p = &self.samples.params;
        let w = demanded_squared_speeds(Layout::Plus, &s.control, s.trig, p);
        self.metrics.record_with_demand(s, &w);
        if self.samples.keeps(s) {
            let speeds = signed_speeds(&w);
            self.samples.write(s, &speeds, &speeds);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Example 4.1 over `steps` control periods, with the steps that start within them.
    fn flight_of(steps: u64) -> Flight {
        let duration = steps as f64 / 1000.0;
        Flight {
            rate_hz: 1000.0,
            duration,
            disturbances: crate::disturbance::Disturbances::paper_steps().until(duration),
            ..Flight::paper_4_1()
        }
    }

    /// Buffers for `n` samples of every field, uninitialised.
    fn buffers(n: usize) -> (Vec<Vec<MaybeUninit<f64>>>, Vec<MaybeUninit<u8>>) {
        let f64s = FIELDS
            .iter()
            .filter(|(f, _)| *f != "flags")
            .map(|&(_, w)| vec![MaybeUninit::uninit(); w * n])
            .collect();
        (f64s, vec![MaybeUninit::uninit(); n])
    }

    fn columns<'a>(
        f: &'a mut [Vec<MaybeUninit<f64>>],
        flags: &'a mut [MaybeUninit<u8>],
    ) -> Columns<'a> {
        let [t, state, reference, control, f_hat, w_norm, attitude_command, eta_r_dd, noise, rotor_commands, rotor_speeds] =
            f
        else {
            unreachable!()
        };
        Columns {
            t,
            state,
            reference,
            control,
            f_hat,
            w_norm,
            attitude_command,
            eta_r_dd,
            flags,
            noise: Some(noise),
            rotor_commands,
            rotor_speeds,
        }
    }

    /// The arrays' contents cannot be read back without `unsafe` (they are `MaybeUninit`);
    /// `tests/test_simulate.py` checks them bit for bit against `TrajectoryRecorder`'s.
    #[test]
    fn a_column_recorder_fills_its_rows_and_stops_at_its_capacity() {
        use crate::closed_loop::{fly, Discard};
        use crate::controller::{AnyController, ControllerKind, Gains};
        let flight = flight_of(300);
        for (every, room) in [(1, 301), (7, 43), (1, 100)] {
            let (mut f, mut flags) = buffers(room);
            let rec = ColumnRecorder::new(&flight, every, columns(&mut f, &mut flags)).unwrap();
            let mut c = AnyController::new(
                ControllerKind::RbfnnIntSmc,
                &flight.params,
                &Gains::default(),
                flight.rate_hz,
            )
            .unwrap();
            let mut rec = (rec, Discard);
            let out = fly(&flight, &mut c, &mut rec).unwrap();
            let kept = (out.samples - 1) / every + 1;
            assert_eq!(
                ColumnRecorder::capacity_for(&flight, every),
                300 / every + 1
            );
            assert_eq!(
                rec.0.len() as u64,
                kept.min(room as u64),
                "every {every}, room {room}"
            );
        }
    }

    #[test]
    fn the_noise_column_may_be_left_out_only_without_noise() {
        use crate::disturbance::NoiseConfig;
        let quiet = flight_of(10);
        let mut noisy = flight_of(10);
        noisy.disturbances.noise = Some(NoiseConfig {
            sd: [0.1; 6],
            seed: 3,
        });
        for (flight, accepted) in [(quiet, true), (noisy, false)] {
            let (mut f, mut flags) = buffers(11);
            let cols = Columns {
                noise: None,
                ..columns(&mut f, &mut flags)
            };
            match ColumnRecorder::new(&flight, 1, cols) {
                Ok(_) => assert!(accepted),
                Err(e) => {
                    assert!(!accepted);
                    assert_eq!(
                        e,
                        ShapeError {
                            field: "noise",
                            len: 0
                        }
                    );
                }
            }
        }
    }

    #[test]
    fn columns_and_metrics_measure_what_the_metrics_measure_alone() {
        use crate::closed_loop::fly;
        use crate::controller::{AnyController, ControllerKind, Gains};
        use crate::metrics::MetricsConfig;
        let v = crate::vehicle::CRAZYFLIE;
        let with_rotors = Flight {
            params: v.params,
            plant: crate::PlantConfig {
                actuators: v.actuators,
                ..Default::default()
            },
            ..flight_of(2000)
        };
        for (flight, every) in [(flight_of(3000), 1), (flight_of(3000), 5), (with_rotors, 2)] {
            let (mut f, mut flags) = buffers(ColumnRecorder::capacity_for(&flight, every) as usize);
            let cfg = MetricsConfig::default();
            let mut rec = (
                ColumnsAndMetrics {
                    samples: ColumnRecorder::new(&flight, every, columns(&mut f, &mut flags))
                        .unwrap(),
                    metrics: MetricsRecorder::new(&flight, cfg),
                },
                MetricsRecorder::new(&flight, cfg),
            );
            let mut c = AnyController::for_vehicle(
                ControllerKind::RbfnnIntSmc,
                &flight.params,
                flight.plant.actuators,
                &Gains::default(),
                flight.rate_hz,
            )
            .unwrap();
            let out = fly(&flight, &mut c, &mut rec).unwrap();
            assert_eq!(
                format!("{:?}", rec.0.metrics.finish()),
                format!("{:?}", rec.1.finish())
            );
            assert_eq!(rec.0.samples.len() as u64, (out.samples - 1) / every + 1);
        }
    }

    #[test]
    fn columns_of_the_wrong_width_are_refused() {
        let (mut f, mut flags) = buffers(10);
        f[1].pop();
        let e = ColumnRecorder::new(&flight_of(9), 1, columns(&mut f, &mut flags)).unwrap_err();
        assert_eq!(
            e,
            ShapeError {
                field: "state",
                len: 119
            }
        );
    }

    #[test]
    fn try_new_reserves_what_new_reserves() {
        let (a, b) = (
            TrajectoryRecorder::new(&flight_of(1000), 3),
            TrajectoryRecorder::try_new(&flight_of(1000), 3).unwrap(),
        );
        let caps = |r: &TrajectoryRecorder| {
            [
                r.t.capacity(),
                r.state.capacity(),
                r.reference.capacity(),
                r.control.capacity(),
                r.f_hat.capacity(),
                r.w_norm.capacity(),
                r.attitude_command.capacity(),
                r.eta_r_dd.capacity(),
                r.flags.capacity(),
                r.noise.capacity(),
                r.rotor_commands.capacity(),
                r.rotor_speeds.capacity(),
            ]
        };
        assert_eq!(caps(&a), caps(&b));
        assert_eq!(b.t.capacity(), 334);
    }

    #[test]
    fn an_impossible_reservation_is_an_error() {
        // 1e8 periods is the most a flight may have, but 2^62 samples would not fit anywhere.
        let e = TrajectoryRecorder::try_new(&flight_of(1 << 62), 1).unwrap_err();
        assert!(e.bytes >= 1 << 62 || e.bytes == u64::MAX, "{e:?}");
        assert!(!e.to_string().is_empty());
        // 2^50 samples: the arithmetic fits, the allocator refuses (8 PB for `t` alone is more
        // than a 47-bit address space), and the refusal comes back as a value.
        let n = (1u64 << 50) + 1;
        let e = TrajectoryRecorder::try_new(&flight_of(1 << 50), 1).unwrap_err();
        assert_eq!(e.bytes, n * TrajectoryRecorder::BYTES_PER_SAMPLE as u64);
        assert!(e.to_string().starts_with("could not reserve"));
    }
}
