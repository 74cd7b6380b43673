"""The table and the figure of docs/own-controller.md: the cascaded PID of cascaded_pid.py
against the paper's controller on Example 4.3 (scenario paper-4.3), on the same Rust plant.

    python docs/own-controller/compare.py            # prints the table, writes the figure here
"""

from __future__ import annotations

import sys
from pathlib import Path

import quadctl

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cascaded_pid import CascadedPID  # noqa: E402

COLUMNS = (
    ("pos_rms_total", "position RMS (m)"),
    ("pos_max_after_transient_total", "max position error after 5 s (m)"),
    ("steady_state_pos_total", "steady-state position error (m)"),
    ("att_rms_total", "attitude RMS (rad)"),
)


def main() -> None:
    scenario = quadctl.scenario("paper-4.3")
    results = [quadctl.simulate(scenario, controller=c) for c in (CascadedPID, "rbfnn-intsmc")]
    print("| controller | " + " | ".join(label for _, label in COLUMNS) + " | force-step recovery x, y, z (s) |")
    print("|---" * (len(COLUMNS) + 2) + "|")
    for r in results:
        m = r.metrics
        recovery = {x["channel"]: x["recovery_time"] for x in m["recovery"]}
        cells = [f"{m[key]:.3g}" for key, _ in COLUMNS]
        cells.append(", ".join(f"{recovery[c]:.2f}" for c in ("x", "y", "z")))
        print(f"| {r.controller} ({r.status}) | " + " | ".join(cells) + " |")
    title = "paper-4.3: position errors, cascaded PID (Python) and the paper's"
    fig = quadctl.plot.position_errors(results, title=title)
    path = HERE / "paper-4.3_position_errors.png"
    fig.savefig(path, dpi=110)
    print(f"\nwrote {path.relative_to(HERE.parent.parent)}")


if __name__ == "__main__":
    main()
