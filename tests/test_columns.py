"""Flat tables of results: every component of every per-sample array becomes one named column
holding exactly the array's values; data frames for flights and batches; a clear message when
pandas is missing."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import quadctl
from quadctl import batch
from quadctl.io import sample_columns
from quadctl.model.labels import CONTROL_LABELS, STATE_LABELS

SHORT = quadctl.scenario("paper-4.1").replace(duration=2.0, disturbances=quadctl.Disturbances())


@pytest.fixture(scope="module")
def flight():
    return quadctl.simulate(SHORT)


def test_columns_are_the_arrays_components(flight):
    cols = sample_columns(flight)
    n = len(flight.t)
    assert all(v.shape == (n,) for v in cols.values())
    names = list(cols)
    assert names[:13] == ["t", *STATE_LABELS]
    assert names[13:25] == [f"{s}_r" for s in STATE_LABELS]
    assert names[25:29] == list(CONTROL_LABELS)
    np.testing.assert_array_equal(cols["t"], flight.t)
    for i, s in enumerate(STATE_LABELS):
        assert np.array_equal(cols[s], flight.state[:, i])
        assert np.array_equal(cols[f"{s}_r"], flight.reference[:, i])
    for i, c in enumerate(CONTROL_LABELS):
        assert np.array_equal(cols[c], flight.control[:, i])
    for i, a in enumerate("xyz"):
        assert np.array_equal(cols[f"f_hat_{a}"], flight.diagnostics["f_hat"][:, i])
    assert np.array_equal(cols["attitude_command_theta"], flight.diagnostics["attitude_command"][:, 1])
    assert np.array_equal(cols["flags"], flight.diagnostics["flags"])
    # Every value of every array is in exactly one column.
    arrays = [flight.t, flight.state, flight.reference, flight.control, *flight.diagnostics.values()]
    arrays += [flight.rotor_commands, flight.rotor_speeds]
    assert np.array_equal(cols["rotor_speed_3"], flight.rotor_speeds[:, 2])
    assert len(cols) == sum(1 if a.ndim == 1 else a.shape[1] for a in arrays)


def test_an_array_without_labels_gets_indexed_columns(flight):
    extra = quadctl.SimResult(**{**flight.__dict__, "diagnostics": {"gain_trace": np.ones((len(flight.t), 2))}})
    cols = sample_columns(extra)
    assert "gain_trace_0" in cols and "gain_trace_1" in cols and "f_hat_x" not in cols


def test_flight_data_frame(flight):
    pytest.importorskip("pandas")
    df = flight.to_dataframe()
    assert df.shape == (len(flight.t), len(sample_columns(flight)))
    assert np.array_equal(df["z"].to_numpy(), flight.state[:, 2])
    assert np.array_equal(df["tau3"].to_numpy(), flight.control[:, 3])
    assert df.attrs["scenario"] == "paper-4.1" and df.attrs["status"] == "completed"
    # The error the paper plots (eq. 13), computed on the frame, is the result's.
    assert np.array_equal((df["x_r"] - df["x"]).to_numpy(), flight.position_error[:, 0])


def test_batch_data_frame():
    pytest.importorskip("pandas")
    b = batch.simulate([SHORT, SHORT.replace(params={"m": 0.8})], controller=["rbfnn-intsmc", "pd-intsmc"], workers=1)
    df = b.to_dataframe()
    assert list(df.columns) == list(b.table)
    assert list(df["controller"]) == ["rbfnn-intsmc", "pd-intsmc"]
    assert np.array_equal(df["pos_rms_total"].to_numpy(), b.table["pos_rms_total"])
    assert df["pos_rms_total"].iloc[0] == quadctl.simulate(SHORT, record="metrics").metrics["pos_rms_total"]


def test_missing_pandas_says_how_to_install_it(flight, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # makes `import pandas` raise ImportError
    with pytest.raises(ImportError, match=r'pip install "quadctl\[pandas\]"'):
        flight.to_dataframe()
    with pytest.raises(ImportError, match="needs pandas"):
        batch.simulate([SHORT], workers=1).to_dataframe()
