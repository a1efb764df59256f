"""Why ALLO's duals miss the eigenvalues: their error over training, for a few step settings.

    python benchmarks/allo_duals.py [--env umaze] [--dim 2] [--updates 6000] [--settings steps|barrier|bias]
                                    [--out results/allo_duals]

ALLO (:mod:`erl_lite.allo`) reads eigenvalue i off its dual, ``-beta_ii / 2``. Its features
carry the eigenvalues (their Rayleigh quotients with the exact lagged Laplacian,
:meth:`erl_lite.allo.AlloObjective.rayleigh_quotients`), so the question is how the duals
move. At a fixed point of the descent-ascent, the features' norm sits where
``2 lambda_i + beta_ii + 2 b err_ii = 0`` and the dual climbs by ``dual_lr * err_ii`` an
update: an offset of the dual decays as ``exp(-t / tau)`` with ``tau = 2 b / dual_lr`` updates
(10,000 at ALLO's b = 0.5 and dual_lr = 1e-4), if the features follow at once. The offset comes
from the first updates, while the features' norms are still far below 1 (err_ii near -1), when
each dual falls by about ``dual_lr`` an update.

This trains, on one maze under the uniform prior (the book's ALLO preset at the book budget,
seed 0; ``num_updates`` = ``--updates``), the settings below (``--settings steps``: the steps of
the descent-ascent; ``barrier``: the barrier coefficient b, which also decides whether the
features become the eigenvectors; ``bias``: b held at 0.25 to 2 with the fast dual step) in one loop
(:func:`erl_lite.laprep.fit_together`: each run is what it is alone) and writes, per setting, the
mean relative error of the duals' and of the Rayleigh quotients' eigenvalues, b and the mean
cosine every 250 updates, the final eigenvalues against the exact ones, and the decay time of
the duals' error measured between ``--updates`` / 6 and the end (before the anneal where there
is none; ``ln(err_a / err_b)`` per update) against ``2 b / dual_lr``. A script, not a test: it
measures.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import erl_lite as erl
from erl_lite.provenance import git_commit, machine
from erl_lite.allo import AlloObjective
from erl_lite.laprep import fit_together

SETTINGS = {
    "steps": {
        "ALLO's (b grows from 0.5)": {},
        "b fixed at 0.5": dict(barrier_rate=0.0),
        "b fixed at 0.5, no anneal": dict(barrier_rate=0.0, anneal=0.0),
        "b fixed at 0.5, dual_lr 1e-3": dict(barrier_rate=0.0, dual_lr=1e-3),
        "b fixed at 0.5, dual_lr 1e-3, no anneal": dict(barrier_rate=0.0, dual_lr=1e-3, anneal=0.0),
    },
    # the barrier coefficient b against the duals' error and the eigenvectors (the features' cosines)
    "barrier": {
        "ALLO's (b grows from 0.5)": {},
        "b grows from 0.1": dict(barrier=0.1),
        "b fixed at 0.25": dict(barrier=0.25, barrier_rate=0.0),
        "b fixed at 0.1": dict(barrier=0.1, barrier_rate=0.0),
        "b fixed at 0.05": dict(barrier=0.05, barrier_rate=0.0),
    },
    # the bias the duals keep once they are fast (dual_lr 1e-3), against b held fixed
    "bias": {f"b fixed at {b}, dual_lr 1e-3": dict(barrier=b, barrier_rate=0.0, dual_lr=1e-3)
             for b in (0.25, 0.5, 1.0, 2.0)},
}


def decay_time(updates: list[int], err: list[float], start: int, end: int) -> float:
    """Updates per e-fold of the error between the rows nearest ``start`` and ``end`` (inf if it does not fall)."""
    i, j = int(np.argmin(np.abs(np.array(updates) - start))), int(np.argmin(np.abs(np.array(updates) - end)))
    ratio = err[i] / err[j]
    return float((updates[j] - updates[i]) / np.log(ratio)) if ratio > 1 else float("inf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="umaze")
    parser.add_argument("--dim", type=int, default=2)
    parser.add_argument("--updates", type=int, default=6000)
    parser.add_argument("--settings", choices=sorted(SETTINGS), default="steps",
                        help="steps: b growing or fixed, dual_lr, the anneal; barrier: b from 0.05 to ALLO's growing 0.5; "
                             "bias: b held at 0.25 to 2 with dual_lr 1e-3")
    parser.add_argument("--out", default="results/allo_duals")
    args = parser.parse_args()
    settings = SETTINGS[args.settings]
    cfgs = [erl.allo_preset(args.env, "book", prior="uniform", dim=args.dim, num_updates=args.updates,
                            log_every=250, **kw) for kw in settings.values()]
    start = time.time()
    runs = fit_together(cfgs, [AlloObjective] * len(cfgs), progress=True, desc="ALLO duals")
    wall = time.time() - start
    commit, dirty = git_commit()
    out = {"env": args.env, "dim": args.dim, "updates": args.updates, "machine": machine(), "git_commit": commit,
           "uncommitted_package_changes": dirty, "wall_s": wall,
           "command": f"python benchmarks/allo_duals.py --env {args.env} --dim {args.dim} --updates {args.updates} "
                      f"--settings {args.settings}",
           "settings": {}}
    print(f"{args.env}, uniform prior, d = {args.dim}, {args.updates} updates, seed 0 ({wall:.0f} s)")
    print(f"{'setting':42s} {'duals':>7s} {'Rayleigh':>9s} {'b':>6s} {'cosine':>7s} {'decay':>8s} {'2b/dual_lr':>10s}")
    for (name, kw), cfg, run in zip(settings.items(), cfgs, runs):
        h, m = run["history"], run["metrics"]
        updates = [r["update"] for r in h]
        err = [r["eigenvalue_error"] for r in h]
        end = args.updates if cfg.anneal == 0 else int(args.updates * (1 - cfg.anneal))
        tau = decay_time(updates, err, args.updates // 6, end)
        theory = 2 * cfg.barrier / cfg.dual_lr  # at b's start; b only grows
        out["settings"][name] = {
            "overrides": kw, "updates": updates, "dual_error": err,
            "rayleigh_error": [r["rayleigh_error"] for r in h], "barrier": [r["barrier"] for r in h],
            "cosine": [r["cosine"] for r in h], "cosines": m["cosines"], "eigenvalues": m["eigenvalues"],
            "rayleigh_eigenvalues": m["rayleigh_eigenvalues"], "exact_eigenvalues": m["exact_eigenvalues"],
            "decay_updates": tau, "decay_theory": theory}
        print(f"{name:42s} {err[-1]:7.0%} {h[-1]['rayleigh_error']:9.1%} {h[-1]['barrier']:6.2f} "
              f"{h[-1]['cosine']:7.3f} {tau:8.0f} {theory:10.0f}")
    first = next(iter(out["settings"].values()))
    print("exact eigenvalues:", np.round(first["exact_eigenvalues"][1:], 4), "; duals of",
          *(f"\n  {n}: {np.round(s['eigenvalues'][1:], 4)}" for n, s in out["settings"].items()))
    path = Path(args.out)
    path.mkdir(parents=True, exist_ok=True)
    name = f"{args.env}-d{args.dim}" + ("" if args.settings == "steps" else f"-{args.settings}") + ".json"
    (path / name).write_text(json.dumps(out, indent=1))
    print(f"wrote {path / name}")


if __name__ == "__main__":
    main()
