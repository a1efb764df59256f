"""How long must the book's runs of Algorithm 1 be? Its verdicts at shorter lengths, read from its own runs.

    python benchmarks/book_length.py [--mazes umaze tmaze fourrooms] [--points 6] [--out results/book_length]

A run of Algorithm 1 for u updates is, bit for bit, the first u updates of a longer run of the same
config: nothing in :func:`erl_lite.erl.train` depends on ``num_updates`` but where it takes its
snapshots (``tests/test_erl.py::test_a_shorter_run_is_the_start_of_a_longer_one``). So the book's runs
give the book's ERL results at every snapshot point u without training anything: the embedding is
the snapshot at u, the history its rows up to u (:func:`truncate`). For each maze and each of the
last ``--points`` snapshot points this computes what the chapters judge on that result:

* Figure 3 (chapter 6): each seed's dynamics rank and reach so far; the check, rank >= 0.9 and reach
  >= 95 % on the mean of seeds 0-2;
* Figures 9 and 10 (chapter 7): :func:`erl_lite.figures.fig9_fig10.claim_checks` with the beta' = 0
  runs cut at the same u;
* Figures 4 and 5 (chapter 8): the evaluation agents trained on the snapshot (5 seeds), each compared
  with the stored baselines' curves by :func:`erl_lite.evaluate.protocol.compare` (final and whole-run
  return), the chapter's comparisons;
* Figure 7 (chapter 10): the reward-shaping agents on the snapshot's phi, :func:`shaping.verdicts`
  (the paper's and ALLO's claims).

Everything but Algorithm 1 comes from the run store (trained there if missing) and the new agents are
stored there too, under the representation id ``<run id>@<u>``. Writes one JSON per maze to ``--out``
with the command, the machine and the date; prints, per maze, the verdicts at each u and the first u
from which every verdict and check stays what it is at the book's length.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from erl_lite import config as C
from erl_lite.envs.gridworld import GridWorld
from erl_lite.evaluate import protocol, shaping
from erl_lite.evaluate.task import eval_preset
from erl_lite.experiments import get_runs, run_id, run_parallel, spec
from erl_lite.figures import fig9_fig10
from erl_lite.metrics import dynamics_rank, pairwise_rank
from erl_lite.progression import ABLATION_SEEDS, PRIORS, SEEDS, final_numbers
from erl_lite.runs import RunStore

ALL_MAZES = ("umaze", "tmaze", "fourrooms")
FIG45_BASELINES = {"lfa": ("laprep", "laprep-d3", "laprep-uniform", "allo"), "control": ("laprep", "laprep-d3", "allo")}


def truncate(result: dict, update: int, env: GridWorld) -> dict:
    """The result ``result``'s run would have returned had it stopped after ``update`` updates, a
    snapshot point of it: embedding, snapshots and history up to there, the final metrics recomputed."""
    points = [int(u) for u in result["snapshot_updates"]]
    if update not in points:
        raise ValueError(f"{update} is not a snapshot point of the run ({points})")
    i = points.index(update)
    history = [row for row in result["history"] if row["update"] <= update]
    if history[-1]["update"] != update:
        raise ValueError(f"the run logged no history row at update {update}")
    emb = np.asarray(result["snapshots"][i])
    metrics = dict(history[-1], dynamics_rank=dynamics_rank(emb, env), pairwise_rank=pairwise_rank(emb, env))
    return dict(result, embedding=emb, snapshots=result["snapshots"][:i + 1],
                snapshot_updates=result["snapshot_updates"][:i + 1], history=history, metrics=metrics)


def _shaping_worker(item):
    cfg, embeddings, root = item
    shaping.get_result(cfg, embeddings, RunStore(root))
    return True


def measure(maze: str, points: int, budget: str, store: RunStore) -> dict:
    env = GridWorld.load(maze)
    seeds = tuple(range(C.EVAL_BUDGET_SEEDS[budget]))  # the evaluation chapters' seeds
    all_seeds = tuple(sorted(set(seeds) | set(SEEDS)))  # and the progression's
    erl_specs = [spec("erl", maze, seed=s, budget=budget) for s in all_seeds]
    abl_specs = {p: [spec("erl", maze, prior=p, seed=s, budget=budget, boredom_weight=0.0)
                     for s in ABLATION_SEEDS[maze]] for p in PRIORS}
    runs = get_runs(erl_specs + abl_specs["nonuniform"] + abl_specs["uniform"], store=store, progress=False)
    n, k = len(all_seeds), len(abl_specs["nonuniform"])
    erl_runs = dict(zip(all_seeds, runs[:n]))
    ablations = {"nonuniform": dict(zip(ABLATION_SEEDS[maze], runs[n:n + k])),
                 "uniform": dict(zip(ABLATION_SEEDS[maze], runs[n + k:]))}
    full = int(erl_runs[0]["snapshot_updates"][-1])
    candidates = [int(u) for u in erl_runs[0]["snapshot_updates"][-points:]]

    # the baselines' curves (Figures 4, 5) and the shaping config (Figure 7), as the chapters fetch them
    base = {a: protocol.get_curves(a, envs=(maze,), representations=FIG45_BASELINES[a], budget=budget,
                                   progress=False, store=store) for a in FIG45_BASELINES}
    embeddings, ids = shaping.get_embeddings((maze,), seeds, budget, store=store, progress=False)
    shaping_cfg = C.replace(shaping.shaping_preset(maze, budget), representation_ids=tuple(ids[maze]))
    erl_ids = {s: run_id(sp, store) for s, sp in zip(all_seeds, erl_specs)}

    # every agent on every cut, computed in parallel and stored; then read back
    cut = {u: {s: truncate(r, u, env) for s, r in erl_runs.items()} for u in candidates}
    eval_items, shaping_items = [], []
    for u in candidates:
        for a in FIG45_BASELINES:
            for s in seeds:
                cfg = eval_preset(a, maze, budget, representation=f"{erl_ids[s]}@{u}", seed=s)
                eval_items.append((u, a, s, cfg))
        emb_u = {**embeddings[maze], **{("erl", s): cut[u][s]["embedding"] for s in seeds}}
        ids_u = tuple((src, s, f"{i}@{u}" if src == "erl" else i) for src, s, i in ids[maze])
        shaping_items.append((u, C.replace(shaping_cfg, representation_ids=ids_u), emb_u))
    missing = [(cfg, cut[u][s]["embedding"]) for u, a, s, cfg in eval_items
               if not store.has(cfg, kind=f"eval-{cfg.agent}")]
    run_parallel(protocol.store_curves_job, [(cfgs, embs, store.root) for cfgs, embs in protocol.batches_of(missing)],
                 None, True, desc=f"{maze}: {len(missing)} evaluation agents")
    run_parallel(_shaping_worker, [(cfg, emb, store.root) for u, cfg, emb in shaping_items
                                   if not store.has(cfg, kind="shaping")], None, True, desc=f"{maze}: shaping")

    rows = []
    for u in candidates:
        finals = {s: final_numbers(cut[u][s], env) for s in all_seeds}
        first3 = [finals[s] for s in SEEDS]
        rank3 = float(np.mean([f["dynamics_rank"] for f in first3]))
        reach3 = float(np.mean([f["reach_fraction"] for f in first3]))
        row = dict(update=u, dynamics_rank={s: f["dynamics_rank"] for s, f in finals.items()},
                   reach_fraction={s: f["reach_fraction"] for s, f in finals.items()},
                   fig3=bool(rank3 >= 0.9 and reach3 >= 0.95), fig3_rank=rank3, fig3_reach=reach3)
        default = {s: cut[u][s] for s in SEEDS}  # chapter 7 compares with the progression's seeds
        for fig, prior in (("fig9", "nonuniform"), ("fig10", "uniform")):
            abl = {s: truncate(r, u, env) for s, r in ablations[prior].items()}
            summary = {maze: {"ablation": {s: final_numbers(r, env) for s, r in abl.items()},
                              "default": {s: final_numbers(r, env) for s, r in default.items()}}}
            row[fig] = fig9_fig10.claim_checks(summary, fig)[maze]
        for a in FIG45_BASELINES:
            curves = dict(base[a])
            curves[maze, "erl"] = [protocol.get_curve(cfg, None, store) for uu, aa, s, cfg in eval_items
                                   if uu == u and aa == a]
            row["fig4" if a == "lfa" else "fig5"] = {
                f"{other} {what}": protocol.compare(curves, maze, "erl", other, fraction=fraction)["verdict"]
                for other in FIG45_BASELINES[a] for what, fraction in (("final", 0.1), ("whole", 1.0))}
        (_, cfg, emb), = [it for it in shaping_items if it[0] == u]
        result = {maze: shaping.get_result(cfg, emb, store)}
        row["fig7"] = {f"{v['a']} vs {v['b']}": v["verdict"] for claims in (shaping.CLAIMS, shaping.ALLO_CLAIMS)
                       for v in shaping.verdicts(result, claims=claims)}
        rows.append(row)

    def verdicts(row):
        return (row["fig3"], row["fig9"], row["fig10"], row["fig4"], row["fig5"], row["fig7"])

    last = verdicts(rows[-1])
    stable = full
    for row in reversed(rows):
        if verdicts(row) != last:
            break
        stable = row["update"]
    return dict(maze=maze, budget=budget, book_updates=full, stable_from=stable, rows=rows)


def describe(out: dict) -> str:
    lines = [f"== {out['maze']}: book length {out['book_updates']}; every verdict as at the book's length "
             f"from {out['stable_from']} updates on"]
    final = out["rows"][-1]
    for row in out["rows"]:
        ranks = " ".join(f"{v:.2f}" for v in row["dynamics_rank"].values())
        changed = [k for k in ("fig3", "fig9", "fig10", "fig4", "fig5", "fig7") if row[k] != final[k]]
        detail = []
        for k in ("fig4", "fig5", "fig7"):
            detail += [f"{k} {c}: {row[k][c]} (book {final[k][c]})" for c in row[k] if row[k][c] != final[k][c]]
        for k in ("fig3", "fig9", "fig10"):
            if row[k] != final[k]:
                detail.append(f"{k}: {row[k]} (book {final[k]})")
        lines.append(f"  u={row['update']:5d}  rank per seed {ranks}  fig3 rank/reach {row['fig3_rank']:.3f}/"
                     f"{row['fig3_reach']:.0%}  changed: {', '.join(changed) or 'none'}")
        lines += [f"           {d}" for d in detail]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", nargs="+", default=list(ALL_MAZES), choices=ALL_MAZES)
    parser.add_argument("--budget", default="book")
    parser.add_argument("--points", type=int, default=6, help="the last POINTS snapshot points of each run")
    parser.add_argument("--out", default="results/book_length")
    args = parser.parse_args()
    store = RunStore()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    for maze in args.mazes:
        start = time.time()
        out = measure(maze, args.points, args.budget, store)
        out.update(command="python benchmarks/book_length.py " + " ".join(sys.argv[1:]),
                   machine=f"{platform.machine()}, {platform.system()}, python {platform.python_version()}",
                   date=time.strftime("%Y-%m-%d"), wall_s=round(time.time() - start, 1))
        (Path(args.out) / f"{maze}.json").write_text(json.dumps(out, indent=1, default=str) + "\n")
        print(describe(out), flush=True)


if __name__ == "__main__":
    main()
