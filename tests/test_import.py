"""``import quadctl`` stays light: matplotlib, pandas and gymnasium are imported when first used."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("matplotlib", "pandas", "tqdm", "dask", "gymnasium")


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys\nprint('\\n'.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return {name.split(".")[0] for name in out.split()}


def test_import_loads_no_plotting_or_data_frame_library():
    loaded = _modules_after("import quadctl")
    assert "numpy" in loaded and "quadctl" in loaded
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_drawing_a_figure_imports_matplotlib():
    loaded = _modules_after(
        "import quadctl\n"
        "s = quadctl.scenario('paper-4.1').replace(duration=0.1, disturbances=quadctl.Disturbances())\n"
        "r = quadctl.simulate(s)\n"
        "quadctl.plot.control_inputs(r)"
    )
    assert "matplotlib" in loaded


def test_gymnasium_loads_with_quadctl_gym_only():
    loaded = _modules_after("import quadctl.gym")
    assert "gymnasium" in loaded and not loaded & {"matplotlib", "pandas"}
