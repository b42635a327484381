"""Wall time of ``groupps reproduce fig4`` (7 methods x 10 seeds x 100 iterations) on each backend
(run on demand, not a test):

    python benchmarks/backends.py

Writes ``benchmarks/results/backends.json``: seconds for serial, local processes (2 workers) and a
local Ray cluster (2 CPUs, its start-up included), the process speed-up over serial, Ray's overhead
over the process backend, and whether every backend wrote the same results.csv.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from groupps.experiments.backends import make_backend
from groupps.experiments.reproduce import reproduce
from groupps.experiments.runner import SweepOptions

RESULTS = Path(__file__).parent / "results" / "backends.json"


def main() -> None:
    seconds: dict[str, float] = {}
    csvs: dict[str, str] = {}
    for name in ("serial", "process", "ray"):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            reproduce("fig4", Path(out), options=SweepOptions(backend=make_backend(name, workers=2)))
            seconds[name] = time.perf_counter() - start
            csvs[name] = (Path(out) / "results.csv").read_text()
        print(f"{name:8s} {seconds[name]:6.1f} s", flush=True)
    results = {
        "seconds": seconds,
        "process_speedup_over_serial": seconds["serial"] / seconds["process"],
        "ray_overhead_over_process": seconds["ray"] / seconds["process"] - 1,
        "identical_results": len(set(csvs.values())) == 1,
    }
    print(json.dumps(results, indent=2))
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
