"""Where the runs of a sweep execute: in this process, in local processes, or on a Ray cluster.

A backend maps a picklable function over items and yields the results as they finish. A run's
numbers never depend on the backend or the number of workers: every run draws its randomness from
``SeedSequence(seed)`` and runs with one BLAS thread (see :func:`one_blas_thread`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Protocol

from threadpoolctl import threadpool_limits

BACKENDS = ("serial", "process", "ray")


def one_blas_thread() -> threadpool_limits:
    """A context limiting BLAS to one thread. The updates multiply small matrices, where BLAS threads
    only compete: two workers with two OpenBLAS threads each on two cores took 65 s for fig4, with
    one thread each 24 s."""
    return threadpool_limits(limits=1, user_api="blas")


class Backend(Protocol):
    """Runs ``fn`` on every item; yields ``fn(item)`` in the order the calls finish."""

    name: str

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]: ...


class SerialBackend:
    """Every call in this process, one after the other."""

    name = "serial"

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        for item in items:
            yield fn(item)


class ProcessBackend:
    """Calls spread over ``workers`` local processes."""

    name = "process"

    def __init__(self, workers: int) -> None:
        if int(workers) != workers or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers}")
        self.workers = int(workers)

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        with ProcessPoolExecutor(max_workers=self.workers) as pool:
            futures = [pool.submit(fn, item) for item in items]
            for future in as_completed(futures):
                yield future.result()


class RayBackend:
    """Calls as Ray tasks of one CPU each, on the cluster at ``address`` (``"auto"``: the running
    cluster; None: a local one, with ``num_cpus`` CPUs). Needs the ``ray`` extra:
    ``pip install "groupps[ray]"``."""

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ValueError('the ray backend needs Ray: pip install "groupps[ray]"') from None
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address, num_cpus=num_cpus if address is None else None, log_to_driver=False)

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        remote = self.ray.remote(num_cpus=1)(_apply)  # ray.remote takes functions, not partials
        pending = [remote.remote(fn, item) for item in items]
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            yield self.ray.get(done[0])


def _apply(fn: Callable[[Any], Any], item: Any) -> Any:
    return fn(item)


def make_backend(name: str, workers: int = 1, address: str | None = None) -> Backend:
    """A backend by name; ``ValueError`` for an unknown name."""
    if name == "serial":
        return SerialBackend()
    if name == "process":
        return ProcessBackend(workers)
    if name == "ray":
        return RayBackend(address, num_cpus=workers)
    raise ValueError(f"unknown backend {name!r}; known: {', '.join(BACKENDS)}")
