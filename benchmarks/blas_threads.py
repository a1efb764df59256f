"""numpy's BLAS and torch on one thread (what ``import erl_lite`` sets, erl_lite/threads.py) against one per core.

    python benchmarks/blas_threads.py [--rounds 3] [--busy N]

Times, in this process and interleaved over ``--rounds`` rounds (the machine may be shared: compare
the ratios of one run), numpy's linear algebra that the chapters run: one 486 x 486 ``eigh`` (the
4-rooms graph), the 8 DCO options of a 4-rooms seed at the smoke budget (``dco.covering_options``,
20,000 samples each: an eigendecomposition per option), and the 4-rooms' exact Laplacian
eigenvectors (``metrics.laplacian_eigenvectors``, d = 10), each with BLAS limited to 1 thread and to
one per core (threadpoolctl); then torch's work outside the trainers (which take one thread
themselves, ``networks.one_torch_thread``): a 128-wide MLP on one row (a policy read at one state,
as the MuJoCo Figure 8 measures do) and on a table of 2,160 rows, with ``torch.set_num_threads``
1 and one per core; and prints the medians and their ratio. ``--busy N`` (default: one per
core) keeps N other processes spinning meanwhile, as a book build keeps every core training runs
while its kernel computes: that is where OpenBLAS's threads, which wait for one another at every
call, lose to one thread. ``--busy 0`` times an idle machine. A script, not a test.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

import erl_lite as erl
from erl_lite import dco


def torch_cases():
    import torch

    from erl_lite.networks import DenseMLP

    net = DenseMLP(2, 8, 128, torch.Generator().manual_seed(0))
    one, table = torch.randn(1, 2), torch.randn(2160, 2)

    def rows(x, times):
        with torch.no_grad():
            for _ in range(times):
                net(x)

    return {"torch MLP on 1 row, 100 calls": lambda: rows(one, 100),
            "torch MLP on 2,160 rows, 10 calls": lambda: rows(table, 10)}


def cases():
    env = erl.GridWorld.from_name("fourrooms")
    a = np.random.default_rng(0).random((env.n_states, env.n_states))
    sym = a + a.T
    return {f"eigh {env.n_states} x {env.n_states}": lambda: np.linalg.eigh(sym),
            "8 DCO options, 4-rooms, 20,000 samples each": lambda: dco.covering_options(env, 8, 20_000, seed=0),
            "exact Laplacian eigenvectors, 4-rooms, d = 10": lambda: erl.laplacian_eigenvectors(env, 10)}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--busy", type=int, default=None, help="spinning processes meanwhile (default: cores)")
    args = parser.parse_args(argv)
    cores = os.cpu_count() or 1
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(cores if args.busy is None else args.busy)]
    try:
        report(cores, len(busy), args.rounds)
    finally:
        for p in busy:
            p.kill()


def report(cores: int, busy: int, rounds: int) -> None:
    blas = [i for i in threadpool_info() if i["user_api"] == "blas"]
    print(f"{cores} cores, {busy} other processes spinning, load average {os.getloadavg()[0]:.1f}; BLAS: "
          + ", ".join(f"{i['internal_api']} {i.get('version', '')}" for i in blas))
    times = {name: {1: [], cores: []} for name in cases()}
    for _ in range(rounds):
        for name, run in cases().items():
            for threads in (1, cores):
                with threadpool_limits(threads, user_api="blas"):
                    run()  # warm
                    t0 = time.perf_counter()
                    run()
                    times[name][threads].append(time.perf_counter() - t0)
    import torch

    for name, run in torch_cases().items():
        times[name] = {1: [], cores: []}
    before = torch.get_num_threads()
    for _ in range(rounds):
        for name, run in torch_cases().items():
            for threads in (1, cores):
                torch.set_num_threads(threads)
                run()  # warm
                t0 = time.perf_counter()
                run()
                times[name][threads].append(time.perf_counter() - t0)
    torch.set_num_threads(before)
    print(f"{'':48s} {'1 thread':>10s} {f'{cores} threads':>10s} {'ratio':>8s}")
    for name, t in times.items():
        one, many = np.median(t[1]), np.median(t[cores])
        print(f"{name:48s} {one * 1e3:8.1f}ms {many * 1e3:8.1f}ms {many / one:7.1f}x")


if __name__ == "__main__":
    main()
