"""Start-up time of the ``groupps`` command (run on demand, not a test):

    python benchmarks/startup.py

Times ``groupps --help``, ``groupps --version`` and ``groupps run --help`` (the median of 7 runs
each, in fresh processes) beside ``python -c pass`` and ``python -c "import numpy"``, and writes
``benchmarks/results/startup.json``. The list of commands imports no command's work, not even NumPy:
the target is under 0.5 s. A command's own help imports its work (NumPy and the registries), but
no heavy dependency (numba, scipy, pycma, matplotlib, MuJoCo, Ray).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).parent / "results" / "startup.json"
COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
    "groupps --help": [sys.executable, "-m", "groupps.cli", "--help"],
    "groupps --version": [sys.executable, "-m", "groupps.cli", "--version"],
    "groupps run --help": [sys.executable, "-m", "groupps.cli", "run", "--help"],
}
REPEATS = 7


def seconds(command: list[str]) -> float:
    """The median wall time of ``command`` over :data:`REPEATS` runs."""
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    report = {name: round(seconds(command), 3) for name, command in COMMANDS.items()}
    heavy = subprocess.run(
        [sys.executable, "-c", "import sys, groupps.cli; print(sorted({'numba', 'scipy', 'cma', "
         "'matplotlib', 'mujoco', 'ray', 'gymnasium'} & set(sys.modules)))"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    report["heavy modules imported by groupps.cli"] = heavy.stdout.strip()
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
