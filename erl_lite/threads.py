"""One BLAS thread and one torch thread per process, as one torch thread per run (:func:`erl_lite.networks.one_torch_thread`).

The package runs its parallel work as processes, one run each (:func:`erl_lite.experiments.run_parallel`,
Ray tasks), and a chapter's kernel works beside them. numpy's OpenBLAS starts a thread per core in each
process; on a shared 2-core machine those threads oversubscribe the cores, and numpy's small dense
linear algebra slows by an order of magnitude: the 486 x 486 eigendecomposition of a 4-rooms DCO
estimate, 8 of them per seed, or the smoke Figure 8 gridworld run (``benchmarks/blas_threads.py``
prints the ratios). torch's own thread pool does the same to the small networks that run outside
the trainers (the trainers take one thread themselves): with the other core busy, a 128-wide MLP on
one row (the MuJoCo Figure 8 measures read a policy or a DCO option's f at one state at a time)
took 27 ms a call on two threads against 0.05 ms on one. :func:`limit_blas` caps numpy's BLAS and
torch's intra-op threads at one in this process and, through ``OPENBLAS_NUM_THREADS``, numpy's in the
processes it starts (the package's workers set their torch thread themselves); ``import erl_lite``
calls it. A user who has set ``OPENBLAS_NUM_THREADS`` (or ``OMP_NUM_THREADS``) keeps what they set.
"""
from __future__ import annotations

import os

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
# set beside OPENBLAS_NUM_THREADS when the cap is ours: a process started by one that imported the
# package (a worker, a notebook kernel under pytest) inherits both, and caps itself again
MARK = "ERL_LITE_THREADS"


def limit_blas(threads: int = 1) -> bool:
    """Cap numpy's BLAS (here and in child processes) and torch (here) at ``threads`` threads, unless the user chose.

    Returns:
        whether the cap was set (False when one of :data:`THREAD_VARIABLES` was already set, other
        than by this function in a parent process).
    """
    inherited = os.environ.get(MARK) == str(threads) and os.environ.get("OPENBLAS_NUM_THREADS") == str(threads)
    if not inherited and any(v in os.environ for v in THREAD_VARIABLES):
        return False
    import numpy  # noqa: F401  (threadpoolctl limits the libraries already loaded)
    from threadpoolctl import threadpool_limits

    os.environ["OPENBLAS_NUM_THREADS"] = os.environ[MARK] = str(threads)
    threadpool_limits(threads, user_api="blas")
    import torch

    torch.set_num_threads(threads)
    return True
