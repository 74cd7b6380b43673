"""The C ABI (rust/quadctl-ffi): the header declares exactly what the library exports, the
firmware library links no allocator, and a C program's control loop computes bit for bit what
``quadctl.Controller`` computes from the same inputs, on a plant that flies the same flight as
``quadctl.simulate``.

The library is built once (``cargo build -p quadctl-ffi --no-default-features --profile
firmware``, a no-op when CI has built it already) and the C example compiled with ``cc``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import firmware_library_dir

import quadctl

ROOT = Path(__file__).resolve().parents[1]
FFI = ROOT / "rust" / "quadctl-ffi"
HEADER = FFI / "include" / "quadctl.h"
EXAMPLE = FFI / "examples" / "fixed_rate_loop.c"
CFLAGS = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{FFI / 'include'}"]
# Allocator entry points: Rust's (mangled, e.g. `_RNvCs..._7___rustc12___rust_alloc`) and the C
# library's.
ALLOCATOR = re.compile(
    r"__rust_(alloc|dealloc|realloc)|__rdl_(alloc|dealloc|realloc)|__rg_alloc"
    r"|^(malloc|calloc|realloc|free|posix_memalign|aligned_alloc|memalign)(@.*)?$"
)
# What the firmware library may take from outside: the C library's memory functions and the
# compiler runtime's 128-bit division helpers (libgcc / compiler-rt).
EXTERNALS_ALLOWED = {"memcpy", "memmove", "memset", "memcmp", "bcmp", "__udivti3", "__umodti3", "__divti3", "__modti3"}
# Columns of the example's output lines.
T, STATE, REF, OUT, W_NORM, F_HAT, FLAGS = 0, slice(1, 13), slice(13, 25), slice(25, 29), 29, slice(30, 33), 33


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    if shutil.which("cc") is None or shutil.which("nm") is None:
        pytest.skip("needs cc and nm")
    lib_dir = firmware_library_dir()
    exe = tmp_path_factory.mktemp("ffi") / "fixed_rate_loop"
    static = lib_dir / "libquadctl_ffi.a"
    subprocess.run(["cc", *CFLAGS, str(EXAMPLE), str(static), "-lm", "-o", str(exe)], check=True)
    return SimpleNamespace(static=static, shared=lib_dir / "libquadctl_ffi.so", example=exe)


def _nm(*args: str) -> list[list[str]]:
    out = subprocess.run(["nm", *args], check=True, capture_output=True, text=True).stdout
    return [line.split() for line in out.splitlines() if line.strip() and not line.endswith(":")]


def _header_functions() -> set[str]:
    text = re.sub(r"/\*.*?\*/", "", HEADER.read_text(), flags=re.S)
    return set(re.findall(r"\b(quadctl_\w+)\s*\(", text))


def test_header_declares_exactly_the_library_exports(built):
    declared = _header_functions()
    assert {"quadctl_controller_init", "quadctl_controller_update", "quadctl_controller_reset"} <= declared
    static = {
        s[2] for s in _nm("-g", "--defined-only", str(built.static)) if len(s) == 3 and s[2].startswith("quadctl")
    }
    shared = {s[2] for s in _nm("-D", "--defined-only", str(built.shared)) if len(s) == 3}
    assert static == declared
    assert shared == declared


def test_firmware_library_links_no_allocator(built):
    # The pattern finds what a std build would hold (names seen in such a build's archive).
    assert all(ALLOCATOR.search(n) for n in ("_RNvCsfLfy6EI15iL_7___rustc12___rust_alloc", "__rg_alloc", "malloc"))
    assert not ALLOCATOR.search("quadctl_controller_align")
    symbols = _nm(str(built.static))
    found = sorted({s[-1] for s in symbols if ALLOCATOR.search(s[-1])})
    assert not found, found
    defined = {s[2] for s in symbols if len(s) == 3}
    external = {s[1] for s in symbols if len(s) == 2 and s[0] == "U"} - defined
    assert external <= EXTERNALS_ALLOWED, sorted(external - EXTERNALS_ALLOWED)


def _run(built, *args: str) -> np.ndarray:
    out = subprocess.run([str(built.example), *args], check=True, capture_output=True, text=True).stdout
    rows = [line.split() for line in out.splitlines() if not line.startswith("#")]
    values = np.array([[float.fromhex(x) for x in row[:FLAGS]] + [float(row[FLAGS])] for row in rows])
    assert values.shape[1] == FLAGS + 1
    return values


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize(
    ("controller", "rate_hz"),
    [
        ("rbfnn-intsmc", 1000.0),
        ("pd-intsmc", 1000.0),
        ("bs-nlhinf", 1000.0),
        ("intbs-nlhinf", 1000.0),
        ("rbfnn-intsmc", 250.0),
    ],
)
def test_c_loop_is_bit_identical_to_the_python_controller(built, controller, rate_hz):
    rows = _run(built, controller, "paper", str(rate_hz), "3")
    assert len(rows) == int(3 * rate_hz)
    ctrl = quadctl.Controller(controller, rate_hz=rate_hz)
    out = np.empty((len(rows), 4))
    w_norm = np.empty(len(rows))
    f_hat = np.empty((len(rows), 3))
    flags = np.empty(len(rows))
    for k, row in enumerate(rows):
        out[k] = ctrl.update(row[T], row[STATE], row[REF])
        d = ctrl.diagnostics()
        w_norm[k], f_hat[k], flags[k] = d["w_norm"], d["f_hat"], d["flags"]
    assert np.array_equal(_bits(out), _bits(rows[:, OUT]))
    assert np.array_equal(_bits(w_norm), _bits(rows[:, W_NORM]))
    assert np.array_equal(_bits(f_hat), _bits(rows[:, F_HAT]))
    assert np.array_equal(flags, rows[:, FLAGS])
    # The loop was closed: the state moved with the commands.
    assert np.ptp(rows[:, STATE][:, 2]) > 0.25 and np.ptp(rows[:, OUT][:, 1]) > 1.0


@pytest.mark.parametrize("controller", quadctl.CONTROLLERS)
@pytest.mark.parametrize("scenario", ["crazyflie-helix", "hummingbird-helix"])
def test_c_loop_on_a_vehicle_has_the_gains_of_a_scenario_naming_none(built, controller, scenario):
    """``quadctl_controller_init_vehicle`` gives the gain rule's gains, the default of every
    flight of a scenario on that vehicle (``Scenario.gains_for``): its outputs are bit for bit
    those of a Python controller given the scenario's gains."""
    s = quadctl.scenario(scenario)
    rows = _run(built, controller, s.vehicle_name, str(s.rate_hz), "1")
    ctrl = quadctl.Controller(controller, vehicle=s.vehicle_name, gains=s.gains_for(controller), rate_hz=s.rate_hz)
    out = np.array([ctrl.update(row[T], row[STATE], row[REF]) for row in rows])
    assert len(rows) == 500 and np.array_equal(_bits(out), _bits(rows[:, OUT]))
    paper = quadctl.Controller(controller, vehicle=s.vehicle_name, gains=quadctl.Gains(), rate_hz=s.rate_hz)
    if controller != "se3":  # the rule's gains are not the paper's: the comparison can tell
        assert not np.array_equal(paper.update(rows[0, T], rows[0, STATE], rows[0, REF]), rows[0, OUT])


def test_c_loop_flies_the_flight_of_quadctl_simulate(built):
    """The example's C plant and reference are the paper's model and Example 4.3's helix: its
    flight is the Rust core's to rounding (different sin/cos implementations)."""
    rows = _run(built, "rbfnn-intsmc", "paper", "1000", "3")
    s = quadctl.scenario("paper-4.3").replace(disturbances=quadctl.Disturbances(), uncertainty=False, duration=3.0)
    r = quadctl.simulate(s, controller="rbfnn-intsmc")
    n = len(rows)
    assert np.array_equal(rows[:, T], r.t[:n])
    assert np.abs(rows[:, REF][:, :3] - r.reference[:n, :3]).max() < 1e-14
    assert np.abs(rows[:, STATE] - r.state[:n]).max() < 1e-10
    assert np.abs(rows[:, OUT] - r.control[:n]).max() < 1e-9
    assert np.linalg.norm(r.position_error[-1]) < 1e-3


def test_c_program_reports_errors_by_code_and_message(built):
    for args, code in ((["pid"], -3), (["rbfnn-intsmc", "no-such-vehicle"], -4), (["rbfnn-intsmc", "paper", "0"], -5)):
        p = subprocess.run([str(built.example), *args], capture_output=True, text=True)
        assert p.returncode == 1 and p.stdout == ""
        assert f"({code})" in p.stderr, p.stderr


CPP_PROGRAM = r"""
#include "quadctl.h"
#include <cstdio>

static_assert(sizeof(quadctl_controller_storage) == QUADCTL_CONTROLLER_SIZE, "storage size");
static_assert(alignof(quadctl_controller_storage) == QUADCTL_CONTROLLER_ALIGN, "storage alignment");
static_assert(sizeof(quadctl_diagnostics) == 128, "diagnostics layout");

int main() {
    static quadctl_controller_storage storage;
    auto *c = reinterpret_cast<quadctl_controller *>(&storage);
    if (quadctl_controller_size() != sizeof storage) return 10;
    if (quadctl_controller_update(c, 0.0, nullptr, nullptr, nullptr) != QUADCTL_ERR_NOT_INITIALIZED) return 11;
    int code = quadctl_controller_init(c, "pd-intsmc", 1000.0);
    if (code != QUADCTL_OK) return 12;
    const double state[12] = {0.5, 0.0, 1.0};
    const double reference[12] = {0.5, 0.0, 1.0};
    double out[4];
    code = quadctl_controller_update(c, 0.0, state, reference, out);
    std::printf("%d %a %a %a %a\n", code, out[0], out[1], out[2], out[3]);
    return code == QUADCTL_OK ? 0 : 13;
}
"""


def test_header_serves_cpp(built, tmp_path):
    """A C++ flight stack (PX4) includes the same header: it compiles as C++17 and the layouts
    are those of the library."""
    if shutil.which("c++") is None:
        pytest.skip("needs a C++ compiler")
    src, exe = tmp_path / "use.cpp", tmp_path / "use"
    src.write_text(CPP_PROGRAM)
    flags = ["-std=c++17", "-Wall", "-Wextra", "-Werror", f"-I{FFI / 'include'}"]
    subprocess.run(["c++", *flags, str(src), str(built.static), "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    assert out[0] == "0"
    hover = quadctl.Controller("pd-intsmc").update(0.0, [0.5, 0.0, 1.0] + [0.0] * 9, [0.5, 0.0, 1.0] + [0.0] * 9)
    assert [float.fromhex(x) for x in out[1:]] == list(hover)
    assert hover[0] == pytest.approx(0.74 * 9.81)  # at rest on the reference: the weight, no torque


def _doc_snippets() -> list[str]:
    text = (ROOT / "docs" / "embedded.md").read_text()
    return re.findall(r"```c\n(.*?)```", text, flags=re.S)


def test_doc_snippets_compile(built, tmp_path):
    snippets = _doc_snippets()
    assert snippets
    for i, code in enumerate(snippets):
        src = tmp_path / f"snippet{i}.c"
        src.write_text(code)
        p = subprocess.run(["cc", *CFLAGS, "-c", str(src), "-o", str(tmp_path / f"snippet{i}.o")], capture_output=True)
        assert p.returncode == 0, f"docs/embedded.md C block {i}:\n{p.stderr.decode()}"
