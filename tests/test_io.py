"""Files of a flight: the ``.npz``, the CSV file and the data frame each give back the whole
result, every field of the dataclass bit for bit; what a format cannot hold is refused naming
the field; JSON keeps "never recovered" apart from "not measured"."""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import struct
import typing

import numpy as np
import pytest

import quadctl
from quadctl.errors import ParameterError
from quadctl.flights.result import SimResult
from quadctl.io import (
    FORMAT,
    load_arrays,
    load_csv,
    load_result,
    recovery_json,
    result_header,
    save_arrays,
    save_csv,
    save_metrics,
)
from quadctl.model.labels import STATE_LABELS


def _short(name: str, duration: float) -> quadctl.Scenario:
    return quadctl.scenario(name).replace(duration=duration, disturbances=quadctl.Disturbances())


def _until(name: str, duration: float) -> quadctl.Scenario:
    """A shipped scenario cut to ``duration``, keeping the disturbances that start by then."""
    s = quadctl.scenario(name)
    d = s.disturbances
    kept = [(m, t) if t <= duration else (0.0, 0.0) for m, t in zip(d.magnitude, d.onset, strict=True)]
    magnitude, onset = zip(*kept, strict=True)
    return s.replace(duration=duration, disturbances=quadctl.Disturbances(magnitude=magnitude, onset=onset))


def _crazyflie() -> quadctl.Scenario:
    s = quadctl.scenario("crazyflie-helix")
    return s.replace(duration=1.0, gains=s.vehicle.gains("rbfnn-intsmc", s.rate_hz))


# The flights every format must carry: a paper example with measurement noise and a step
# disturbance (its recovery measured), a real vehicle with rotors, a decimated recording, one
# of metrics only, a diverged one (status and message) and one of the reference backend.
FLIGHTS = {
    "paper-4.2": lambda: quadctl.simulate(_until("paper-4.2", 6.0)),
    "crazyflie-rotors": lambda: quadctl.simulate(_crazyflie()),
    "crazyflie-record-7": lambda: quadctl.simulate(_crazyflie(), record=7),
    "paper-4.1-metrics-only": lambda: quadctl.simulate(_until("paper-4.1", 6.0), record="metrics"),
    "diverged": lambda: quadctl.simulate(
        quadctl.scenario("paper-4.1").replace(rate_hz=100.0, substeps=4, gains={"filter_wn": 80.0})
    ),
    "reference-backend": lambda: quadctl.simulate(_short("paper-4.3", 0.3), "bs-nlhinf", backend="reference"),
}


@functools.cache
def flown(name: str) -> SimResult:
    return FLIGHTS[name]()


def _via_npz(r: SimResult, folder) -> SimResult:
    return load_result(save_arrays(r, folder / "flight.npz"))


def _via_csv(r: SimResult, folder) -> SimResult:
    return load_result(save_csv(r, folder / "flight.csv"))


def _via_pandas(r: SimResult, folder) -> SimResult:
    pytest.importorskip("pandas")
    return SimResult.from_dataframe(r.to_dataframe())


FORMATS = {"npz": _via_npz, "csv": _via_csv, "pandas": _via_pandas}


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    cache: dict[tuple[str, str], SimResult] = {}

    def get(fmt: str, flight: str) -> tuple[SimResult, SimResult]:
        if (fmt, flight) not in cache:
            folder = tmp_path_factory.mktemp(f"{fmt}-{flight}")
            cache[fmt, flight] = FORMATS[fmt](flown(flight), folder)
        return flown(flight), cache[fmt, flight]

    return get


def _bits(a: np.ndarray) -> tuple[str, tuple[int, ...], bytes]:
    """What "bit for bit" compares: dtype, shape and the bytes of the values."""
    return a.dtype.str, a.shape, np.ascontiguousarray(a).tobytes()


def _same(x: object, y: object) -> bool:
    """Equal values of the same types, floats by their bits (NaN's sign included)."""
    if type(x) is not type(y):
        return False
    if isinstance(x, float):
        return struct.pack("<d", x) == struct.pack("<d", y)
    if isinstance(x, np.ndarray):
        return _bits(x) == _bits(y)
    if isinstance(x, list):
        return len(x) == len(y) and all(_same(a, b) for a, b in zip(x, y, strict=True))
    if isinstance(x, dict):
        return list(x) == list(y) and all(_same(x[k], y[k]) for k in x)
    return x == y


# Every field of the dataclass is a row of the table, so that a field added to SimResult is
# checked by every format from the start; the array fields are the ones typed np.ndarray.
FIELDS = [f.name for f in dataclasses.fields(SimResult)]
ARRAY_FIELDS = [name for name, hint in typing.get_type_hints(SimResult).items() if hint is np.ndarray]
DIAGNOSTICS = list(quadctl.simulate(_short("paper-4.1", 0.01)).diagnostics)


def test_the_table_covers_the_dataclass():
    assert {"t", "state", "reference", "control", "rotor_commands", "rotor_speeds"} <= set(ARRAY_FIELDS)
    assert set(DIAGNOSTICS) == {"f_hat", "w_norm", "attitude_command", "eta_r_dd", "flags", "noise"}
    assert {"scenario", "controller", "backend", "status", "t_end", "message", "metrics", "diagnostics"} <= set(FIELDS)
    # The flights cover what the formats must carry: rotor speeds of real rotors, measurement
    # noise, set flags, a recovery, samples dropped by decimation, none at all, a NaN metric.
    paper, rotors, every7 = flown("paper-4.2"), flown("crazyflie-rotors"), flown("crazyflie-record-7")
    assert rotors.scenario.actuators is not None and rotors.rotor_speeds.min() > 0
    assert np.abs(paper.diagnostics["noise"]).max() > 0.1
    assert paper.metrics["recovery"][0]["channel"] == "x"
    assert math.isnan(rotors.metrics["pos_rms_after_transient_total"])  # 1 s: no time after the transient
    assert len(every7.t) == 501 // 7 + 1 and np.array_equal(every7.t, rotors.t[::7])
    assert len(flown("paper-4.1-metrics-only").t) == 0
    assert flown("diverged").status == "diverged" and flown("diverged").message
    assert any(flown(f).diagnostics["flags"].any() for f in FLIGHTS)


@pytest.mark.parametrize("flight", FLIGHTS)
@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("field", FIELDS)
def test_every_field_comes_back_bit_for_bit(round_trip, fmt, flight, field):
    saved, back = round_trip(fmt, flight)
    a, b = getattr(saved, field), getattr(back, field)
    if field in ARRAY_FIELDS:
        assert isinstance(b, np.ndarray) and _bits(a) == _bits(b)
    elif field == "diagnostics":
        assert list(a) == list(b)
        assert all(_bits(a[k]) == _bits(b[k]) for k in a)
    elif field == "scenario":
        assert a == b and a is not b
    else:
        assert _same(a, b), f"{field}: {a!r} came back as {b!r}"


@pytest.mark.parametrize("flight", FLIGHTS)
@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("name", DIAGNOSTICS)
def test_every_diagnostic_comes_back_bit_for_bit(round_trip, fmt, flight, name):
    saved, back = round_trip(fmt, flight)
    assert _bits(saved.diagnostics[name]) == _bits(back.diagnostics[name])


@pytest.mark.parametrize("flight", FLIGHTS)
@pytest.mark.parametrize("fmt", FORMATS)
def test_what_is_derived_comes_back_too(round_trip, fmt, flight):
    """The setpoints (the trajectory sampled at ``t``) and the tracking error come from the
    fields, so they come back bit for bit; so does the metrics table's line of the flight."""
    saved, back = round_trip(fmt, flight)
    assert _bits(saved.setpoints) == _bits(back.setpoints)
    assert _bits(saved.error) == _bits(back.error)
    assert quadctl.metrics.metrics_table([saved]) == quadctl.metrics.metrics_table([back])


def test_save_arrays_keeps_every_field(tmp_path):
    r = flown("crazyflie-rotors")
    path = save_arrays(r, tmp_path / "flight.npz")
    with np.load(path) as data:
        names = set(data.files)
        header = json.loads(str(data["quadctl_header"]))
    assert names == {*ARRAY_FIELDS, *(f"diag_{k}" for k in r.diagnostics), "quadctl_header"}
    arrays = load_arrays(path)
    assert set(arrays) == names - {"quadctl_header"}
    for name in ARRAY_FIELDS:
        assert _bits(arrays[name]) == _bits(getattr(r, name)), name
    for name, values in r.diagnostics.items():
        assert _bits(arrays[f"diag_{name}"]) == _bits(values), name
    # Everything that is not an array is in the header, under its field's name.
    assert set(FIELDS) - set(ARRAY_FIELDS) - {"diagnostics"} <= set(header)
    assert header["format"] == FORMAT and header["scenario"] == "crazyflie-helix"
    assert header["metrics"]["rotor_speed_max"] == r.metrics["rotor_speed_max"] > 0


def test_a_path_without_the_suffix_gives_the_file_written(tmp_path):
    r = flown("paper-4.1-metrics-only")
    path = save_arrays(r, tmp_path / "noext")
    assert path == tmp_path / "noext.npz" and path.is_file() and not (tmp_path / "noext").exists()
    assert _same(load_result(path).metrics, r.metrics)
    assert save_arrays(r, tmp_path / "flight.v2") == tmp_path / "flight.v2.npz"
    assert save_arrays(r, str(tmp_path / "a.npz")) == tmp_path / "a.npz"


def test_csv_reads_back_to_the_arrays_exactly(tmp_path):
    r = quadctl.simulate(_short("paper-4.3", 3.0), controller="bs-nlhinf")
    path = save_csv(r, tmp_path / "flight.csv")
    with path.open(newline="") as f:
        lines = f.readlines()
    comments = [line for line in lines if line.startswith("#")]
    assert lines[: len(comments)] == comments and comments[0] == f'# format: "{FORMAT}"\r\n'
    rows = list(csv.reader(lines[len(comments) :]))
    assert rows[0][:13] == ["t", *STATE_LABELS]
    assert len(rows) == len(r.t) + 1 and {len(row) for row in rows} == {len(rows[0])}
    back = load_csv(path)
    assert np.array_equal(back["t"], r.t)
    assert np.array_equal(np.column_stack([back[s] for s in STATE_LABELS]), r.state)
    assert np.array_equal(np.column_stack([back[f"{s}_r"] for s in STATE_LABELS]), r.reference)
    assert np.array_equal(np.column_stack([back[c] for c in ("T", "tau1", "tau2", "tau3")]), r.control)
    assert np.array_equal(back["w_norm"], r.diagnostics["w_norm"])
    assert back["flags"].dtype == np.uint8 and np.array_equal(back["flags"], r.diagnostics["flags"])
    assert all(float(x) == int(x) for x in (row[rows[0].index("flags")] for row in rows[1:]))


def test_pandas_reads_the_csv_table(tmp_path):
    pd = pytest.importorskip("pandas")
    r = flown("crazyflie-rotors")
    path = save_csv(r, tmp_path / "flight.csv")
    df = pd.read_csv(path, comment="#")
    columns = load_csv(path)
    assert list(df.columns) == list(columns) and len(df) == len(r.t)
    assert np.array_equal(df["rotor_speed_2"].to_numpy(), r.rotor_speeds[:, 1])
    floats = [c for c, v in columns.items() if v.dtype == np.float64]
    assert all(_bits(df[c].to_numpy()) == _bits(columns[c]) for c in floats)


def test_non_finite_values_round_trip(tmp_path):
    r = quadctl.simulate(_short("paper-4.1", 0.01))
    r.state[1, 0], r.state[2, 1], r.state[3, 2] = np.nan, np.inf, -np.inf
    r.state[4, 3] = 5e-324  # the smallest subnormal
    r.state[5, 4] = -0.0
    r.control[1, 0] = -np.nan  # the sign bit set: what x86 gives for 0/0
    assert np.signbit(r.control[1, 0])
    back = load_csv(save_csv(r, tmp_path / "odd.csv"))
    assert _bits(np.column_stack([back[s] for s in STATE_LABELS])) == _bits(r.state)
    assert _bits(load_result(tmp_path / "odd.csv").control) == _bits(r.control)


@pytest.mark.parametrize("fmt", FORMATS)
def test_odd_floats_of_the_other_fields_come_back_by_their_bits(tmp_path, fmt):
    """A NaN with its sign bit set (what x86 gives for 0/0) or a payload, which JSON's ``NaN``
    would make the default NaN, in the metrics and in ``t_end``."""
    r = flown("crazyflie-record-7")
    minus_nan, payload = np.array([0xFFF8_0000_0000_0000, 0x7FF0_0000_0000_0001], dtype=np.uint64).view(np.float64)
    metrics = {**r.metrics, "odd": [float(minus_nan), float(payload), -0.0, math.inf, 5e-324]}
    odd = dataclasses.replace(r, metrics=metrics, t_end=float(minus_nan))
    back = FORMATS[fmt](odd, tmp_path)
    assert _same(back.metrics, odd.metrics) and _same(back.t_end, odd.t_end)
    assert math.copysign(1.0, back.t_end) == -1.0


def test_what_a_format_cannot_hold_is_refused_naming_it(tmp_path):
    r = flown("crazyflie-record-7")
    n = len(r.t)
    payload = np.array([0x7FF8_0000_0000_0001], dtype=np.uint64).view(np.float64)
    odd = dataclasses.replace(r, state=r.state.copy())
    odd.state[3, 0] = payload[0]
    with pytest.raises(ParameterError, match=r"column 'x', row 3: a NaN with payload bits 0x7ff8000000000001"):
        save_csv(odd, tmp_path / "x.csv")
    assert _bits(load_result(save_arrays(odd, tmp_path / "x.npz")).state) == _bits(odd.state)  # npz keeps it

    other_rows = dataclasses.replace(r, diagnostics={**r.diagnostics, "trace": np.ones((n + 1, 2))})
    for save in (save_csv, lambda res, _: res.to_dataframe()):
        with pytest.raises(ParameterError, match=r"SimResult.diagnostics\['trace'\] has shape \(73, 2\)") as e:
            save(other_rows, tmp_path / "trace.csv")
        assert e.value.field == "SimResult.diagnostics['trace']"
    kept = load_result(save_arrays(other_rows, tmp_path / "trace.npz"))
    assert _bits(kept.diagnostics["trace"]) == _bits(other_rows.diagnostics["trace"])

    cases = {
        r"SimResult.diagnostics\['z'\] has dtype complex128": dataclasses.replace(
            r, diagnostics={**r.diagnostics, "z": np.zeros(n, complex)}
        ),
        r"SimResult.metrics\['pos_rms'\]: a value of type tuple cannot be saved": dataclasses.replace(
            r, metrics={**r.metrics, "pos_rms": tuple(r.metrics["pos_rms"])}
        ),
        r"SimResult.metrics\['mine'\]\[1\]: a value of type ndarray cannot be saved": dataclasses.replace(
            r, metrics={"mine": [1.0, np.zeros(2)]}
        ),
        r"SimResult.message: a value of type bytes cannot be saved": dataclasses.replace(r, message=b"stop"),
        r"SimResult.metrics\['mine'\]: the key 'float64 bits' is reserved": dataclasses.replace(
            r, metrics={"mine": {"float64 bits": "0"}}
        ),
        r"SimResult.diagnostics\['x'\] gives the column 'x'": dataclasses.replace(
            r, diagnostics={**r.diagnostics, "x": np.zeros(n)}
        ),
    }
    for message, bad in cases.items():
        savers = [save_csv] if "gives the column" in message else [save_arrays, save_csv]
        for save in savers:
            with pytest.raises(ParameterError, match=message):
                save(bad, tmp_path / "bad")
    assert not list(tmp_path.glob("bad*"))  # refused before a file is written


def test_empty_rotor_arrays_of_a_flight_with_samples_come_back(tmp_path):
    """A result built without rotor arrays has them empty whatever its samples: no column,
    and the layout gives the (0, 4) arrays back."""
    r = flown("paper-4.2")
    bare = dataclasses.replace(r, rotor_commands=np.zeros((0, 4)), rotor_speeds=np.zeros((0, 4)))
    assert not any(c.startswith("rotor") for c in load_csv(save_csv(bare, tmp_path / "bare.csv")))
    for back in (load_result(tmp_path / "bare.csv"), load_result(save_arrays(bare, tmp_path / "bare.npz"))):
        assert back.rotor_speeds.shape == (0, 4) and _bits(back.state) == _bits(r.state)


def test_a_metrics_only_csv_has_the_header_and_no_rows(tmp_path):
    r = flown("paper-4.1-metrics-only")
    path = save_csv(r, tmp_path / "m.csv")
    lines = path.read_text().splitlines()
    table = [line for line in lines if not line.startswith("#")]
    assert len(table) == 1 and table[0].startswith("t,x,y,z,")
    columns = load_csv(path)
    assert all(len(v) == 0 for v in columns.values()) and columns["flags"].dtype == np.uint8
    assert load_result(path).metrics["recovery"] == r.metrics["recovery"]


def test_an_edited_frame_is_refused_naming_the_column():
    pytest.importorskip("pandas")
    r = flown("crazyflie-record-7")
    df = r.to_dataframe()
    assert df.attrs["scenario"] == "crazyflie-helix" and df.attrs["status"] == "completed"
    assert json.loads(df.attrs["arrays"])["rotor_speeds"]["columns"][0] == "rotor_speed_1"
    assert _same(json.loads(df.attrs["metrics"]), r.metrics)
    assert df["flags"].dtype == np.uint8
    added = df.assign(err=df["x_r"] - df["x"])
    with pytest.raises(ParameterError, match="column 'err' is none of the result's arrays"):
        SimResult.from_dataframe(added)
    with pytest.raises(ParameterError, match=r"SimResult.diagnostics\['flags'\]: column 'flags' holds float64"):
        SimResult.from_dataframe(df.astype({"flags": float}))
    with pytest.raises(ParameterError, match=r"SimResult.t: column 't' has 10 rows, the array had 72"):
        SimResult.from_dataframe(df.head(10))
    with pytest.raises(ParameterError, match=r"SimResult.state: the table has no column 'psid'"):
        SimResult.from_dataframe(df.drop(columns="psid"))
    bare = df.copy()
    bare.attrs = {}
    with pytest.raises(ParameterError, match="attrs have no 'arrays' layout"):
        SimResult.from_dataframe(bare)


def test_files_without_the_header_are_read_as_arrays_only(tmp_path):
    r = flown("crazyflie-record-7")
    old = tmp_path / "old.csv"
    old.write_text("t,x\n0.0,1.5\n0.002,nan\n")
    assert set(load_csv(old)) == {"t", "x"} and load_csv(old)["x"].dtype == np.float64
    with pytest.raises(ParameterError, match="no '# key: <JSON>' header lines"):
        load_result(old)
    np.savez(tmp_path / "old.npz", t=r.t, state=r.state)
    assert _bits(load_arrays(tmp_path / "old.npz")["state"]) == _bits(r.state)
    with pytest.raises(ParameterError, match="no 'quadctl_header' entry"):
        load_result(tmp_path / "old.npz")


def test_a_header_entry_this_version_does_not_know_is_refused(tmp_path):
    r = flown("crazyflie-record-7")
    path = save_csv(r, tmp_path / "f.csv")
    text = path.read_text()
    (tmp_path / "newer.csv").write_text(text.replace("# status:", '# pilot: "me"\n# status:', 1))
    with pytest.raises(ParameterError, match="the entry 'pilot' is no field of a SimResult"):
        load_result(tmp_path / "newer.csv")
    (tmp_path / "later.csv").write_text(text.replace(FORMAT, "quadctl-result 2", 1))
    with pytest.raises(ParameterError, match="not a quadctl result"):
        load_result(tmp_path / "later.csv")


def test_the_header_is_what_the_json_and_the_frame_carry():
    r = flown("paper-4.2")
    header = result_header(r)
    assert list(header)[:2] == ["format", "scenario"] and list(header)[-2:] == ["arrays", "scenario_toml"]
    assert quadctl.io.parse_scenario(header["scenario_toml"]) == r.scenario
    assert header["metrics"] is not r.metrics and _same(header["metrics"], r.metrics)


def test_json_distinguishes_never_recovered_from_not_measured(tmp_path):
    s = quadctl.scenario("paper-4.1")
    # 100 Hz is too slow for the attitude gains: the flight diverges at 0.18 s, before every
    # disturbance onset, so no recovery is measured.
    diverged = quadctl.simulate(s.replace(rate_hz=100.0, substeps=4, gains={"filter_wn": 80.0}), record="metrics")
    assert diverged.status == "diverged"
    assert all(math.isnan(x["recovery_time"]) for x in diverged.metrics["recovery"])
    doc = json.loads(save_metrics(diverged, tmp_path / "d.json").read_text())
    assert {x["outcome"] for x in doc["metrics"]["recovery"]} == {"not measured"}
    assert all(x["recovery_time"] is None for x in doc["metrics"]["recovery"])

    flown_ = quadctl.simulate(s, record="metrics")
    entries = [
        dict(flown_.metrics["recovery"][0], recovery_time=1.25),
        dict(flown_.metrics["recovery"][1], recovery_time=None),
        dict(flown_.metrics["recovery"][2], recovery_time=math.nan),
    ]
    doc = json.loads(
        save_metrics(dataclasses.replace(flown_, metrics={"recovery": entries}), tmp_path / "f.json").read_text()
    )
    got = [(x["channel"], x["recovery_time"], x["outcome"]) for x in doc["metrics"]["recovery"]]
    assert got == [("x", 1.25, "recovered"), ("phi", None, "never"), ("y", None, "not measured")]
    assert recovery_json([]) == []
    # The result's own files keep None and NaN apart without help.
    back = load_result(save_arrays(dataclasses.replace(flown_, metrics={"recovery": entries}), tmp_path / "r"))
    assert _same(back.metrics["recovery"], entries)
