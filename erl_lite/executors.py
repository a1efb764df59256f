"""Executors: where the runs that the run store is missing are trained.

An executor maps a function over items and returns the results in the order of
the items. :func:`erl_lite.experiments.get_runs` gives it one item per missing
run; each item trains its run and writes it into the run store itself, atomically
(:meth:`erl_lite.runs.RunStore.get_or_run`), so the results travel through the
store, not through the executor.

* :class:`LocalExecutor` (the default): spawned processes of this machine with one
  torch thread each (:func:`run_parallel`), two independent runs on two cores. The
  workers are kept for the next call (a spawned worker imports torch: seconds of a
  core each time) while nothing they inherited at their start has changed.
* :class:`RayExecutor`: one Ray task (``ray.remote``, one CPU, one torch thread) per
  item, on the cluster that ``ray.init(address=...)`` connects to. Ray is an
  optional extra: ``pip install -e '.[ray]'``. On a cluster the run store
  (``$ERL_RUN_DIR``) must be storage that every worker sees under the same path,
  and every worker must have the same ``erl_lite``.

A run is trained the same way on either executor: same config, same result, bit for bit.

Which one :func:`get_executor` picks: its argument, else the choice of
:func:`use` (what ``python -m erl_lite figure --executor ray --address ADDR``
sets), else ``$ERL_EXECUTOR`` (``local`` or ``ray``), else ``local``. The Ray
address is the argument, else ``$RAY_ADDRESS`` (read by Ray itself); with neither,
Ray joins the cluster that ``ray start`` started on this machine, else starts one here.

Example::

    runs = get_runs([spec("erl", "umaze", seed=s, budget="paper") for s in range(32)],
                    executor=get_executor("ray", "auto"))
"""
from __future__ import annotations

import atexit
import importlib.util
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context
from typing import Callable

from tqdm.auto import tqdm

EXECUTORS = ("local", "ray")
_CHOICE: tuple[str | None, str | None] = (None, None)  # (name, address) set by use()


def default_processes() -> int:
    """``$ERL_PROCESSES``, else the number of cores (at most 4)."""
    return int(os.environ.get("ERL_PROCESSES") or min(4, os.cpu_count() or 1))


def _one_torch_thread():
    import torch

    torch.set_num_threads(1)


_WORKERS: dict = {}  # the pool run_parallel keeps between calls: {"key": _inherited(n), "pool": the executor}


def _inherited(processes: int) -> tuple:
    """What a spawned worker takes from this process at its start: its environment (but for the name
    of the running test, which pytest changes at every test), working directory and import path."""
    env = tuple(sorted((k, v) for k, v in os.environ.items() if k != "PYTEST_CURRENT_TEST"))
    return processes, env, os.getcwd(), tuple(sys.path)


def shutdown_workers(kill: bool = False) -> None:
    """Stop the worker processes :func:`run_parallel` keeps (at exit, or when it needs other ones).

    Args:
        kill: terminate them now, with whatever they are running (after an error or an interrupt),
            instead of letting them finish.
    """
    pool = _WORKERS.pop("pool", None)
    _WORKERS.pop("key", None)
    if pool is None:
        return
    if kill:
        for proc in list((getattr(pool, "_processes", None) or {}).values()):  # no public way in 3.11
            proc.terminate()
    pool.shutdown(wait=not kill, cancel_futures=True)


atexit.register(shutdown_workers)


def _workers(processes: int) -> ProcessPoolExecutor:
    """The kept pool of ``processes`` spawned workers, started anew if what they inherited has changed."""
    key = _inherited(processes)
    if _WORKERS.get("key") != key:
        shutdown_workers()
        ctx = get_context("spawn")  # fork after torch has started its thread pools can hang
        # workers start as the items come (none idle): fewer items than processes start fewer workers
        _WORKERS.update(key=key, pool=ProcessPoolExecutor(processes, mp_context=ctx,
                                                          initializer=_one_torch_thread))
    return _WORKERS["pool"]


def run_parallel(fn, items: list, processes: int | None = None, progress: bool = True,
                 desc: str | None = None) -> list:
    """``[fn(item) for item in items]``, computed ``processes`` at a time; the results in the order of ``items``.

    Each worker is a spawned process with one torch thread; ``fn`` (a module-level function) and the
    items must pickle. With one process or fewer than two items, everything runs in this process.
    The workers are kept for the next call with as many processes, while this process's
    environment, working directory and import path are unchanged (:func:`shutdown_workers`); an
    error or an interrupt stops them, so nothing of an unfinished call runs on.

    Args:
        processes: worker processes (default :func:`default_processes`); 1 runs in this process.
        progress: a bar over the items (in this process: only when there are two or more).
        desc: the bar's label.
    """
    items = list(items)
    processes = default_processes() if processes is None else processes
    if processes > 1 and len(items) > 1:
        pool = _workers(processes)
        try:
            return list(tqdm(pool.map(fn, items), total=len(items), desc=desc, disable=not progress))
        except BaseException:
            shutdown_workers(kill=True)
            raise
    return [fn(item) for item in tqdm(items, desc=desc, disable=not progress or len(items) < 2)]


class LocalExecutor:
    """Processes of this machine, ``processes`` at a time (default :func:`default_processes`)."""

    name = "local"

    def __init__(self, processes: int | None = None):
        self.processes = processes

    def map(self, fn: Callable, items: list, progress: bool = True, desc: str | None = None) -> list:
        """:func:`run_parallel` of ``fn`` over ``items``."""
        return run_parallel(fn, items, self.processes, progress, desc)


def _in_one_torch_thread(fn: Callable, item):
    """``fn(item)`` with one torch thread, as in a local worker process (the body of a Ray task)."""
    _one_torch_thread()
    return fn(item)


class RayExecutor:
    """One Ray task per item, each with one CPU and one torch thread.

    Args:
        address: the cluster, as ``ray.init`` takes it (``auto``, ``HOST:6379``, ``ray://HOST:10001``);
            default ``$RAY_ADDRESS``, else this machine's (``ray start``'s, or a new one). Ignored when
            Ray is already initialised in this process (a test's local instance, a notebook's).
    """

    name = "ray"

    def __init__(self, address: str | None = None):
        if importlib.util.find_spec("ray") is None:
            raise ValueError("the ray executor needs Ray: pip install -e '.[ray]' (or pip install 'ray>=2.9')")
        self.address = address

    def map(self, fn: Callable, items: list, progress: bool = True, desc: str | None = None) -> list:
        """``[fn(item) for item in items]``, one Ray task each; raises the first task's error that comes back."""
        items = list(items)
        if not items:
            return []  # nothing to train: no connection to the cluster
        import ray

        if not ray.is_initialized():
            ray.init(address=self.address)
        task = ray.remote(num_cpus=1)(_in_one_torch_thread)
        refs = [task.remote(fn, item) for item in items]
        pending = list(refs)
        with tqdm(total=len(refs), desc=desc, disable=not progress) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                ray.get(done)  # a failed task raises here, as soon as it is back
                bar.update(len(done))
        return ray.get(refs)


def get_executor(name: str | None = None, address: str | None = None, processes: int | None = None):
    """The executor ``name`` (``local`` or ``ray``): by default :func:`use`'s choice, else
    ``$ERL_EXECUTOR``, else ``local``.

    Args:
        address: the Ray cluster (ray only; default :func:`use`'s, else ``$RAY_ADDRESS``).
        processes: local worker processes (local only; default :func:`default_processes`).
    """
    chosen, chosen_address = _CHOICE
    name = name or chosen or os.environ.get("ERL_EXECUTOR") or "local"
    address = address or chosen_address
    if name == "local":
        if address:
            raise ValueError(f"an address ({address}) is for the ray executor: add --executor ray")
        return LocalExecutor(processes)
    if name == "ray":
        return RayExecutor(address)
    raise ValueError(f"unknown executor {name!r}; known executors: {', '.join(EXECUTORS)}")


@contextmanager
def use(name: str | None = None, address: str | None = None):
    """Within the block, :func:`get_executor` (so every :func:`erl_lite.experiments.get_runs`) picks
    ``name`` at ``address``; checked now, so that a bad choice fails before any training."""
    global _CHOICE
    get_executor(name, address)
    before, _CHOICE = _CHOICE, (name or _CHOICE[0], address or _CHOICE[1])
    try:
        yield
    finally:
        _CHOICE = before
