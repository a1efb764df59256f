"""What keeping run_parallel's worker processes saves: successive calls, kept workers against fresh ones.

    python benchmarks/kept_workers.py [--calls 5] [--processes 2]

A chapter calls :func:`erl_lite.executors.run_parallel` several times (a pool per ``get_runs`` or
``get_curves`` call); each fresh spawned worker imports torch and the package before its first item.
This times ``--calls`` successive ``get_runs`` calls, each missing two small real runs (4-update smoke
ERL runs of the U-maze and the T-maze, two jobs, into a temporary run store), once with the workers kept between calls (the
default) and once with them stopped after every call (:func:`erl_lite.executors.shutdown_workers`,
what every call paid before), in the same process, and prints the wall time of each and their ratio.
A script, not a test: it measures.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from erl_lite.executors import run_parallel, shutdown_workers
from erl_lite.experiments import get_runs, spec
from erl_lite.runs import RunStore


def calls(n: int, processes: int, root: Path, keep: bool) -> float:
    """Wall seconds of ``n`` successive ``get_runs`` calls, each training two missing smoke runs."""
    t0 = time.perf_counter()
    for i in range(n):
        specs = [spec("erl", maze, seed=i, budget="smoke") for maze in ("umaze", "tmaze")]
        get_runs(specs, processes=processes, progress=False, store=RunStore(root / f"{keep}-{i}"))
        if not keep:
            shutdown_workers()
    shutdown_workers()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5)
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    run_parallel(abs, [1, 2], args.processes, progress=False)  # warm the file cache of the imports
    shutdown_workers()
    with tempfile.TemporaryDirectory() as tmp:
        fresh = calls(args.calls, args.processes, Path(tmp), keep=False)
        kept = calls(args.calls, args.processes, Path(tmp), keep=True)
    print(f"{args.calls} get_runs calls of two smoke ERL runs on {args.processes} processes: "
          f"fresh workers every call {fresh:.1f} s, kept workers {kept:.1f} s; ratio {kept / fresh:.2f} "
          f"({(fresh - kept) / (args.calls - 1):.1f} s saved a call after the first)")


if __name__ == "__main__":
    main()
