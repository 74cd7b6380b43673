"""The memory a batch's metrics row takes while the batch collects it: the figure behind
``quadctl.flights.memory.ROW_BYTES`` (docs/reliability.md), by ``tracemalloc``.

    python3 benches/row_bytes.py [N]

flies ``N`` (default 8,000) short metrics-only paper-4.1 flights in one ``monte_carlo`` call
and prints the peak and the kept memory per row; ``ROW_BYTES`` is the peak, rounded up.
"""

from __future__ import annotations

import sys
import tracemalloc

import quadctl
from quadctl import batch
from quadctl.flights.memory import ROW_BYTES


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 8000
    s = quadctl.scenario("paper-4.1").replace(duration=0.01, disturbances=quadctl.Disturbances())
    batch.monte_carlo(s, 10, progress=False)  # imports and first-call work outside the count
    tracemalloc.start()
    r = batch.monte_carlo(s, n, vary={"params.m": ("uniform", 0.6, 0.9)}, progress=False)
    kept, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"{n} flights, {len(r.table)} columns: peak {peak / n:,.0f} bytes a row, kept {kept / n:,.0f}")
    print(f"ROW_BYTES = {ROW_BYTES:,} (the peak, rounded up)")


if __name__ == "__main__":
    main()
