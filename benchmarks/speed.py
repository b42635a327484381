"""Speed and memory of the GrouPS update (run on demand, not a test).

    python benchmarks/speed.py [--skip-fig4] [--repeat 7]

Writes ``benchmarks/results/speed.json`` and prints a table:

a. one GrouPS update at the paper's size (15 kept rollouts, T = 25, D = 12, p = 11, K = 6), with
   exactly 20 inner sweeps and with the convergence stop, against pycma's ``tell`` on the same
   132-dimensional problem with population 30; the ratio is measured in the same run, the calls
   timed in turn;
b. the update's time and peak memory (tracemalloc) as D, T and the number of rollouts grow tenfold
   twice (the other sizes at the paper's values; groups of 4 action dimensions);
c. the wall time of ``groupps reproduce fig4`` at its default size on 2 workers (kept from the
   last run with ``--skip-fig4``);
d. a whole ``tell`` of GrouPS's ``classic``, ``adaptive``, ``memory``, ``unmirrored``, ``moment``
   and ``default`` profiles on the bimanual task (the paper's size, 30 rollouts), after 20 updates,
   so that the memory is full, against pycma's ``tell`` in the same run, and the bytes the memory
   holds.

Times are medians over ``--repeat`` runs; this machine is shared, so compare ratios, not seconds.
Parts a and b run with one BLAS thread, as every run of ``groupps run`` and ``reproduce`` does
(``groupps.experiments.backends.one_blas_thread``), pycma's tell included.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path

import cma
import numpy as np

from groupps import BimanualReaching, GrouPS
from groupps.algorithms import vb
from groupps.algorithms.groups import profile
from groupps.experiments.backends import ProcessBackend, one_blas_thread
from groupps.experiments.reproduce import EXPERIMENTS, reproduce
from groupps.experiments.runner import SweepOptions
from groupps.features import gaussian_time_features
from groupps.grouping import Grouping

RESULTS = Path(__file__).parent / "results" / "speed.json"


def median_time(fn: Callable[[], object], repeat: int) -> float:
    """Median wall time of ``fn()`` in seconds, after one warm-up call."""
    times = []
    for _ in range(repeat + 1):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times[1:]))


def interleaved_median_times(
    fns: Sequence[Callable[[], object]], repeat: int, setups: Sequence[Callable[[], object] | None]
) -> list[float]:
    """Median wall times of several callables timed in turn, one call of each per round, so that a
    change in the machine's load hits all of them alike (the ratios are what is reported)."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat + 1):
        for fn, setup, record in zip(fns, setups, times, strict=True):
            if setup is not None:
                setup()
            start = time.perf_counter()
            fn()
            record.append(time.perf_counter() - start)
    return [float(np.median(record[1:])) for record in times]


def peak_memory(fn: Callable[[], object]) -> int:
    """Peak bytes allocated (tracemalloc, numpy included) while ``fn()`` runs."""
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return int(peak)


def update_problem(rollouts: int = 30, steps: int = 25, dim: int = 12, n_features: int = 11, latent: int = 6):
    """A GrouPS update's inputs: the kept half of ``rollouts`` controllers' actions and a start point."""
    rng = np.random.default_rng(0)
    kept = rollouts // 2
    phi = gaussian_time_features(steps, np.linspace(-0.1 * steps, 1.1 * steps, n_features), steps / 8)
    grouping = Grouping.from_lists([list(range(i, min(i + 4, dim))) for i in range(0, dim, 4)])
    w = 0.3 * rng.standard_normal((dim, latent))
    controllers = w @ rng.standard_normal((kept, latent, n_features)) + 0.3 * rng.standard_normal(
        (kept, dim, n_features)
    )
    weights = rng.uniform(0.5, 1.5, kept)
    g = grouping.n_groups
    start = (np.zeros((dim, n_features)), w, np.full(g, 10.0), np.ones((g, latent)))
    return controllers, phi, weights, grouping, start


def groups_update(problem, tol: float | None, per_step: bool = False) -> Callable[[], vb.GFAPosterior]:
    """One GrouPS update (building the data, initialising q, the sweeps) as a callable: on the
    controllers' virtual steps, as GrouPS runs it with time features, or with ``per_step`` on the
    actions at every step, as with state features."""
    controllers, phi, weights, grouping, (m, w, tau, alpha) = problem
    actions = np.einsum("hdp,tp->htd", controllers, phi)

    def update() -> vb.GFAPosterior:
        if per_step:
            data = vb.GFAData.build(actions, phi, weights, grouping)
        else:
            data = vb.GFAData.from_controllers(controllers, phi, weights, grouping)
        priors = vb.Priors(m, sigma2=100.0, a_alpha=1e-3, b_alpha=1e-3, a_tau=10.0, b_tau=10.0)
        post = vb.initial_posterior(data, m, w, tau, alpha, priors)
        return vb.fit_posterior(post, data, priors, max_sweeps=20, tol=tol)

    return update


def cma_tell(dim: int = 132, popsize: int = 30) -> tuple[Callable[[], None], Callable[[], None]]:
    """pycma's tell on a sphere, and an untimed setup that asks for a fresh population."""
    es = cma.CMAEvolutionStrategy(np.zeros(dim), 0.5, {"popsize": popsize, "verbose": -9, "seed": 1})
    state: dict[str, list] = {}

    def ask() -> None:
        state["x"] = es.ask()
        state["f"] = [float(np.sum(x**2)) for x in state["x"]]

    def tell() -> None:
        es.tell(state["x"], state["f"])

    return tell, ask


def measure_updates(repeat: int) -> dict[str, object]:
    """Parts a and b: the update at the paper's size against pycma's tell, and its growth."""
    paper = update_problem()
    tell, ask = cma_tell()
    t_steps, t20, tstop, tcma = interleaved_median_times(
        [
            groups_update(paper, None, per_step=True),
            groups_update(paper, None),
            groups_update(paper, 1e-6),
            tell,
        ],
        repeat * 5,
        [None, None, None, ask],
    )
    sweeps = len(groups_update(paper, 1e-6)().elbo)
    results: dict[str, object] = {
        "paper_size": {
            "groups_20_sweeps_s": t20,
            "groups_20_sweeps_per_step_data_s": t_steps,
            "groups_convergence_stop_s": tstop,
            "convergence_stop_sweeps": sweeps,
            "pycma_tell_s": tcma,
            "ratio_20_sweeps": t20 / tcma,
            "ratio_convergence_stop": tstop / tcma,
        }
    }
    print(
        f"a. GrouPS update on the actions at every step (state features), 20 sweeps: {t_steps * 1e3:.2f} ms"
    )
    print(
        f"   GrouPS update, 20 sweeps: {t20 * 1e3:.2f} ms; "
        f"with the stop ({sweeps} sweeps): {tstop * 1e3:.2f} ms"
    )
    print(
        f"   pycma tell (132-d, population 30): {tcma * 1e3:.2f} ms; "
        f"ratios {t20 / tcma:.2f} and {tstop / tcma:.2f}"
    )
    scaling = []
    for name, sizes in (("dim", (12, 120, 1200)), ("steps", (25, 250, 2500)), ("rollouts", (30, 300, 3000))):
        base = None
        for size in sizes:
            problem = update_problem(**{name: size})
            update = groups_update(problem, None)  # (the actions themselves are not part of the data)
            seconds = median_time(update, max(2, repeat // 2))
            memory = peak_memory(update)
            controllers, phi = problem[:2]
            data_bytes = 8 * controllers.shape[0] * phi.shape[0] * controllers.shape[1]  # the kept actions
            base = base or (seconds, memory)
            row = {
                "grows": name,
                "size": size,
                "seconds": seconds,
                "time_ratio": seconds / base[0],
                "peak_bytes": memory,
                "memory_ratio": memory / base[1],
                "actions_bytes": data_bytes,
            }
            scaling.append(row)
            print(
                f"b. {name:8s} {size:5d}: {seconds * 1e3:9.2f} ms (x{row['time_ratio']:7.1f}), "
                f"peak {memory / 2**20:8.2f} MiB (x{row['memory_ratio']:6.1f}), "
                f"actions {data_bytes / 2**20:.2f} MiB"
            )
    results["scaling"] = scaling
    return results


def profile_tells(repeat: int) -> dict[str, object]:
    """Part d: one whole GrouPS tell per profile against pycma's tell, timed in turn."""
    task = BimanualReaching()
    tells, setups, optimizers = [], [], {}
    for name in ("classic", "adaptive", "memory", "unmirrored", "moment", "default"):
        opt = GrouPS(task.features, task.groupings["four"], profile(name), seed=0)
        for _ in range(20):
            k = opt.ask()
            opt.tell(k, task.returns(k))
        batch: dict[str, np.ndarray] = {}

        def ask(opt: GrouPS = opt, batch: dict[str, np.ndarray] = batch) -> None:
            batch["k"] = opt.ask()
            batch["r"] = task.returns(batch["k"])

        def tell(opt: GrouPS = opt, batch: dict[str, np.ndarray] = batch) -> None:
            opt.tell(batch["k"], batch["r"])

        tells.append(tell)
        setups.append(ask)
        optimizers[name] = opt
    cma_tell_fn, cma_ask = cma_tell()
    times = interleaved_median_times([*tells, cma_tell_fn], repeat * 5, [*setups, cma_ask])
    results: dict[str, object] = {"pycma_tell_s": times[-1]}
    for (name, opt), seconds in zip(optimizers.items(), times[:-1], strict=True):
        memory_bytes = 0 if opt._memory is None else opt._memory.moment.nbytes
        results[name] = {
            "tell_s": seconds,
            "ratio_to_pycma_tell": seconds / times[-1],
            "memory_bytes": memory_bytes,
        }
        print(
            f"d. GrouPS {name:10s} tell: {seconds * 1e3:6.2f} ms, {seconds / times[-1]:.2f} x pycma's tell "
            f"({times[-1] * 1e3:.2f} ms); memory {memory_bytes} bytes"
        )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--skip-fig4", action="store_true")
    args = parser.parse_args()
    results: dict[str, object] = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__, "cma": cma.__version__},
    }
    with one_blas_thread():
        results.update(measure_updates(args.repeat))
        results["profile_tells"] = profile_tells(args.repeat)
    if args.skip_fig4 and RESULTS.exists():
        results["fig4_wall_s"] = json.loads(RESULTS.read_text()).get("fig4_wall_s")
    else:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            reproduce("fig4", Path(out), options=SweepOptions(backend=ProcessBackend(2)))
            results["fig4_wall_s"] = time.perf_counter() - start
        methods = len(EXPERIMENTS["fig4"].methods)
        print(
            f"c. groupps reproduce fig4 ({methods} methods x 10 seeds x 100 iterations, 2 workers): "
            f"{results['fig4_wall_s']:.1f} s"
        )
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
