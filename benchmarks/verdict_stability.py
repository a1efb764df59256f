"""Do the gridworld verdicts hold under other seeds and other numerics? The runs behind the study.

    python benchmarks/verdict_stability.py --maze fourrooms --seeds 0-9 --updates 7000 [--out results/stability]
    ATEN_CPU_CAPABILITY=default python benchmarks/verdict_stability.py --maze fourrooms --seeds 0-9 --updates 7000
    python benchmarks/verdict_stability.py --verdicts all --seeds 5-9    (or --verdicts fig4,fig5)
    python benchmarks/verdict_stability.py --fig3-from-histories

``--fig3-from-histories``: Figure 3's entry of the verdicts files for seeds 0-4 and 5-9 under every
kernels of the ``<maze>-<kernels>.json`` history files, read at each maze's book budget instead of
trained again (the rank of a run at update u is the rank of a u-update run, bit for bit); an entry
already computed is kept.

``--verdicts``: every gridworld claim's main check (:mod:`erl_lite.evaluate.main_checks`, the function
the chapters call) computed with ``--seeds`` at the book budget, each figure's runs from the run store
(trained if missing: point ``ERL_RUN_DIR`` at a store of their own), stored figure by figure in
``--out/verdicts-seeds-<first>-<last>-<kernels>.json`` (a figure already there is kept, so a stopped
study goes on where it stopped); :func:`erl_lite.evaluate.stability.verdict_agreement` compares the
files and :func:`erl_lite.evaluate.stability.study_verdict` pools them.

Trains Algorithm 1's default run of ``--maze`` (the book's settings, non-uniform prior) for ``--updates``
updates, every seed of ``--seeds`` together (:func:`erl_lite.experiments.train_together`), and stores each
seed's history (update, dynamics rank, reach) in ``--out/<maze>-<kernels>.json``, where ``<kernels>`` is
the CPU capability torch runs its kernels with (``torch.backends.cpu.get_cpu_capability()``: ``AVX2``,
``AVX512``, ... natively, ``DEFAULT`` under ``ATEN_CPU_CAPABILITY=default``, torch's non-vectorised
kernels, whose ``tanh`` gives other bits). A run of u updates is, bit for bit, the first u updates of a
longer one (``tests/test_erl.py::test_a_shorter_run_is_the_start_of_a_longer_one``), so one long run per
seed gives its result at every budget up to ``--updates``: :mod:`erl_lite.evaluate.stability` reads these
files and computes Figure 3's verdict per group of seeds, kernels and budget (``--report`` prints it).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import datetime, timezone
from pathlib import Path


from erl_lite import config as C
from erl_lite import runs
from erl_lite.evaluate.main_checks import FIGURES
from erl_lite.experiments import PRESETS, train_together
from erl_lite.provenance import git_commit
from erl_lite.runs import write_json

KEYS = ("update", "dynamics_rank", "reach")


def parse_seeds(text: str) -> list[int]:
    """``0-9`` or ``0,1,2`` -> a list of seeds."""
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-"))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def provenance(argv) -> dict:
    """The command, the package's commit (and whether it had uncommitted changes) and the machine."""
    commit, dirty = git_commit()
    return dict(command="python benchmarks/verdict_stability.py " + " ".join(argv or __import__("sys").argv[1:]),
                git_commit=commit, uncommitted_package_changes=dirty,
                machine=f"{platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}")


def fig3_from_histories(args, argv) -> int:
    """Figure 3's entry of each verdicts file (seeds 0-4 and 5-9, every kernels) from the history files."""
    from erl_lite.evaluate import stability
    from erl_lite.evaluate.main_checks import from_per_seed

    study = stability.load(args.out)
    kernels = sorted({k for _, k in study})
    for k in kernels:
        for seeds in ((0, 1, 2, 3, 4), (5, 6, 7, 8, 9)):
            files = {m: study[m, k] for m in ("umaze", "tmaze", "fourrooms") if (m, k) in study}
            if len(files) < 3 or not all(str(s) in d["histories"] for d in files.values() for s in seeds):
                continue
            per_seed = {m: [stability.outcomes(d, C.BUDGET_UPDATES_BY_MAZE["book"][m])[s][0] for s in seeds]
                        for m, d in files.items()}
            status, checks = from_per_seed("fig3", per_seed)
            path = Path(args.out) / f"verdicts-seeds-{seeds[0]}-{seeds[-1]}-{k.lower()}.json"
            data = json.loads(path.read_text()) if path.is_file() else dict(
                seeds=list(seeds), kernels=k, aten_cpu_capability=next(iter(files.values()))["aten_cpu_capability"],
                budget="book", figures={})
            if "fig3" in data["figures"]:
                print(f"{path}: fig3 kept")
                continue
            src = sorted(files.values(), key=lambda d: d["started_utc"])[-1]
            data["figures"]["fig3"] = dict(
                status=status, checks={c: v.to_dict() for c, v in checks.items()}, per_seed=per_seed,
                read_from=[f"results/stability/{m}-{k.lower()}.json" for m in files],
                **provenance(argv), started_utc=src["started_utc"],
                wall_s=round(sum(d["wall_s"] * len(seeds) / len(d["seeds"]) for d in files.values()), 1))
            data["figures"]["fig3"].update(git_commit=src["git_commit"], machine=src["machine"])
            write_json(path, data)
            print(f"{path}: fig3 {status} (from the history files)")
    return 0


def verdicts(args, argv) -> int:
    """The ``--verdicts`` study: each figure's main check on ``--seeds``, stored as it finishes."""
    from erl_lite.evaluate.main_checks import compute

    figures = FIGURES if args.verdicts == "all" else tuple(args.verdicts.split(","))
    unknown = [f for f in figures if f not in FIGURES]
    if unknown:
        raise SystemExit(f"unknown figure(s) {', '.join(unknown)}; choose from {', '.join(FIGURES)}")
    seeds = parse_seeds(args.seeds)
    path = Path(args.out) / f"verdicts-seeds-{seeds[0]}-{seeds[-1]}-{runs.kernels().lower()}.json"
    data = json.loads(path.read_text()) if path.is_file() else dict(
        seeds=seeds, kernels=runs.kernels(), aten_cpu_capability=os.environ.get("ATEN_CPU_CAPABILITY", ""),
        budget=C.get_budget(), figures={})
    if data["seeds"] != seeds:
        raise SystemExit(f"{path} holds seeds {data['seeds']}, not {seeds}")
    for fig in figures:
        if fig in data["figures"]:
            print(f"{fig}: kept from {path}")
            continue
        t0, started = time.perf_counter(), datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        out = compute(fig, seeds, progress=True)
        out.update(provenance(argv), started_utc=started, wall_s=round(time.perf_counter() - t0, 1))
        data["figures"][fig] = out
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, data)
        print(f"{fig}: {out['status']} ({out['wall_s']:.0f} s) -> {path}", flush=True)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maze", choices=("umaze", "tmaze", "fourrooms"))
    parser.add_argument("--seeds", default="0-9")
    parser.add_argument("--updates", type=int, default=C.BUDGET_UPDATES["paper"])
    parser.add_argument("--out", default="results/stability")
    parser.add_argument("--report", action="store_true", help="print the study's verdicts from --out and stop")
    parser.add_argument("--verdicts", metavar="FIGURES",
                        help="'all' or a comma list of " + ", ".join(FIGURES) + ": their main checks on --seeds")
    parser.add_argument("--fig3-from-histories", action="store_true",
                        help="write Figure 3's verdicts entries from the history files in --out and stop")
    args = parser.parse_args(argv)
    if args.fig3_from_histories:
        return fig3_from_histories(args, argv)
    if args.verdicts:
        return verdicts(args, argv)
    if args.report:
        from erl_lite.evaluate import stability

        print(stability.report(stability.load(args.out)))
        return 0
    if args.maze is None:
        parser.error("--maze is required unless --report")
    seeds = parse_seeds(args.seeds)
    kernels = runs.kernels()
    base = PRESETS["erl"](args.maze, "book", prior="nonuniform", seed=0)
    cfgs = [C.replace(base, seed=s, num_updates=args.updates, log_every=50) for s in seeds]
    started = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    t0 = time.perf_counter()
    results = train_together(["erl"] * len(cfgs), cfgs, progress=True)
    wall = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{args.maze}-{kernels.lower()}.json"
    write_json(path, dict(
        maze=args.maze, kernels=kernels, aten_cpu_capability=os.environ.get("ATEN_CPU_CAPABILITY", ""),
        updates=args.updates, config=C.to_dict(base), seeds=seeds,
        histories={str(s): {k: [row[k] for row in r["history"]] for k in KEYS} for s, r in zip(seeds, results)},
        **provenance(argv),
        started_utc=started, wall_s=round(wall, 1)))
    print(f"wrote {path} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
