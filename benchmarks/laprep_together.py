"""Per-run cost of Lap-rep and ALLO runs trained together, against one run at a time.

    python benchmarks/laprep_together.py [--env umaze] [--updates 1000] [--runs 5] [--rounds 3]

Trains ``--runs`` book-budget runs of one method on one maze (seeds 0, 1, ...; ``num_updates`` =
``--updates``) one at a time with :func:`erl_lite.laprep.fit_online` (the naive way) and together
with :func:`erl_lite.laprep.fit_together`, interleaved over ``--rounds`` rounds after an untimed
warm-up, and prints the seconds of each and their ratio (together / one at a time, the medians of
the same rounds), for Lap-rep, ALLO and the two mixed. Every run's result is checked to be the
same, bit for bit, both ways.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from erl_lite.allo import AlloObjective
from erl_lite.config import replace
from erl_lite.experiments import make_config
from erl_lite.laprep import LapRepObjective, fit_online, fit_together
from erl_lite.threads import limit_blas

OBJECTIVES = {"laprep": LapRepObjective, "allo": AlloObjective}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="umaze")
    parser.add_argument("--updates", type=int, default=1000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    limit_blas()

    def configs(methods):
        return [replace(make_config(m, args.env, prior="nonuniform", seed=i, budget="book",
                                    **({"dim": 2} if m == "allo" else {})), num_updates=args.updates)
                for i, m in enumerate(methods)]

    cases = {"laprep": ["laprep"] * args.runs, "allo": ["allo"] * args.runs,
             "mixed": [("laprep", "allo")[i % 2] for i in range(args.runs)]}
    warm = [replace(c, num_updates=5) for c in configs(["laprep", "allo"])]
    fit_together(warm, [LapRepObjective, AlloObjective], progress=False)
    print(f"{args.env}, {args.runs} runs of {args.updates} updates, one torch thread")
    for name, methods in cases.items():
        cfgs, objs = configs(methods), [OBJECTIVES[m] for m in methods]
        alone_s, together_s = [], []
        for _ in range(args.rounds):
            t = time.perf_counter()
            alone = [fit_online(c, o, False, "") for c, o in zip(cfgs, objs)]
            alone_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            together = fit_together(cfgs, objs, progress=False)
            together_s.append(time.perf_counter() - t)
            assert all(np.array_equal(a["embedding"], b["embedding"]) for a, b in zip(alone, together))
        a, b = float(np.median(alone_s)), float(np.median(together_s))
        print(f"{name:7s} one at a time {a:6.2f} s ({1000 * a / args.runs / args.updates:.2f} ms per run-update)"
              f"  together {b:6.2f} s  ratio {b / a:.2f}  (every result the same bit for bit)")


if __name__ == "__main__":
    main()
