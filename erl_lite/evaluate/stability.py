"""The verdict-stability study: does Figure 3's verdict hold under other seeds and other numerics?

``benchmarks/verdict_stability.py`` trains each gridworld's default run of Algorithm 1 for seeds 0-9
together, for the paper's 7,000 updates, once with torch's native CPU kernels and once under
``ATEN_CPU_CAPABILITY=default`` (its non-vectorised kernels, other bits from ``tanh``), and stores every
seed's history in ``results/stability/<maze>-<kernels>.json``. A run of u updates is the first u updates
of a longer one, so each file gives every seed's result at every budget up to 7,000 (:func:`outcomes`).
:func:`table` computes Figure 3's per-maze verdict (:mod:`erl_lite.evaluate.fig3`) for every group of
seeds (0-4, 5-9, 0-9), kernels and budget, and :func:`agreement` asks what the issue asks of a budget:
do the variations (seeds 0-4 against 5-9; native against default kernels) give the same class, each
estimate inside the other's interval?
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

from ..envs.gridworld import GridWorld
from . import fig3
from . import verdict as V

GROUPS = {"seeds 0-4": tuple(range(5)), "seeds 5-9": tuple(range(5, 10)), "seeds 0-9": tuple(range(10))}


def load(folder: str | Path) -> dict:
    """{(maze, kernels): the study file's dict} of every ``<maze>-<kernels>.json`` in ``folder``."""
    out = {}
    for path in sorted(Path(folder).glob("*-*.json")):
        data = json.loads(path.read_text())
        if "histories" in data:
            out[data["maze"], data["kernels"]] = data
    return out


@functools.lru_cache(maxsize=None)
def _furthest(maze: str) -> int:
    """The maze's furthest BFS distance from s0 (one BFS per maze, not one per budget of a rate curve)."""
    env = GridWorld.from_name(maze)
    return int(env.distances(env.start).max())


def outcomes(data: dict, budget: int) -> dict:
    """{seed: (dynamics rank at ``budget``, reach so far at ``budget`` as a fraction of the furthest)}."""
    furthest = _furthest(data["maze"])
    out = {}
    for seed, h in data["histories"].items():
        updates = np.asarray(h["update"])
        if budget not in updates:
            raise ValueError(f"{data['maze']}: no history row at update {budget} (rows every "
                             f"{updates[0]} updates up to {updates[-1]})")
        upto = updates <= budget
        out[int(seed)] = (float(np.asarray(h["dynamics_rank"])[updates == budget][0]),
                          float(np.asarray(h["reach"])[upto].max() / furthest))
    return out


def group_verdict(data: dict, budget: int, seeds, check: str = "orders") -> V.Verdict:
    """Figure 3's verdict on one maze from ``seeds`` of a study file at ``budget`` updates: its main
    check (``orders``) or the reach beside it (``explores``), :func:`erl_lite.evaluate.fig3.maze_verdicts`."""
    got = outcomes(data, budget)
    missing = [s for s in seeds if s not in got]
    if missing:
        raise ValueError(f"{data['maze']}: seeds {missing} are not in the study file")
    return fig3.maze_verdicts([got[s][0] for s in seeds], [got[s][1] for s in seeds])[check]


def table(study: dict, budgets: dict) -> list[dict]:
    """One row per (maze, kernels, budget, group) with the main check's ``verdict`` and the reach's
    (``explores``): ``budgets`` {maze: [updates, ...]}."""
    rows = []
    for (maze, kernels), data in sorted(study.items()):
        for budget in budgets.get(maze, ()):
            for group, seeds in GROUPS.items():
                if all(str(s) in data["histories"] for s in seeds):
                    rows.append(dict(maze=maze, kernels=kernels, budget=budget, group=group,
                                     verdict=group_verdict(data, budget, seeds),
                                     explores=group_verdict(data, budget, seeds, "explores")))
    return rows


def pooled(study: dict, maze: str, budget: int) -> dict | None:
    """Both kernels' runs of ``maze`` at ``budget`` as one set (each seed under each kernels is a run):
    {"verdict": main check, "explores": the reach, "runs": n}, or None without two kernels' files."""
    keys = sorted(k for k in study if k[0] == maze)
    if len(keys) < 2:
        return None
    got = [o for k in keys for o in outcomes(study[k], budget).values()]
    per = fig3.maze_verdicts([r for r, _ in got], [f for _, f in got])
    return dict(verdict=per["orders"], explores=per["explores"], runs=len(got))


def _agree(a: V.Verdict, b: V.Verdict) -> bool:
    return a.status == b.status and b.low <= a.estimate <= b.high and a.low <= b.estimate <= a.high


def agreement(rows: list[dict]) -> list[dict]:
    """Per (maze, budget): do seeds 0-4 and 5-9 agree under each kernels, and do the kernels agree on
    seeds 0-9 (same class, each estimate inside the other's interval)?"""
    by = {(r["maze"], r["kernels"], r["budget"], r["group"]): r["verdict"] for r in rows}
    out = []
    for maze, budget in sorted({(r["maze"], r["budget"]) for r in rows}):
        kernels = sorted({k for m, k, b, _ in by if (m, b) == (maze, budget)})
        row = dict(maze=maze, budget=budget)
        for k in kernels:
            a, b = by.get((maze, k, budget, "seeds 0-4")), by.get((maze, k, budget, "seeds 5-9"))
            row[f"seeds agree ({k})"] = None if a is None or b is None else _agree(a, b)
        if len(kernels) == 2:
            a, b = (by.get((maze, k, budget, "seeds 0-9")) for k in kernels)
            row["kernels agree"] = None if a is None or b is None else _agree(a, b)
        out.append(row)
    return out


def report(study: dict, budgets: dict | None = None) -> str:
    """The study as text: every group's verdict at the book's and the paper's budget, then the agreements."""
    from .. import config as C

    if budgets is None:
        budgets = {m: sorted({C.BUDGET_UPDATES_BY_MAZE["book"][m], C.BUDGET_UPDATES["paper"]}) for m, _ in study}
    rows = table(study, budgets)
    lines = [f"{r['maze']:9s} {r['kernels']:8s} {r['budget']:5d} {r['group']:10s} {r['verdict'].label:25s} "
             f"{r['verdict'].describe()}; reach: {r['explores'].describe()}" for r in rows]
    lines += [", ".join(f"{k} {v}" for k, v in a.items()) for a in agreement(rows)]
    for maze, budget in sorted({(r["maze"], r["budget"]) for r in rows}):
        both = pooled(study, maze, budget)
        if both is not None:
            lines.append(f"{maze} {budget} both kernels, {both['runs']} runs: {both['verdict'].label}, "
                         f"{both['verdict'].describe()}; reach: {both['explores'].describe()}")
    return "\n".join(lines)


def rate_curve(data: dict, seeds=None, every: int = 200) -> dict:
    """Figure 3's main rate over ``seeds`` (default: all) of a study file at every ``every`` updates:
    {updates [B], rate [B], low [B], high [B], orders [S, B] (each seed: does it order the maze there),
    explores [S, B] (the reach check beside it)}."""
    seeds = sorted(int(s) for s in data["histories"]) if seeds is None else list(seeds)
    logged = np.asarray(data["histories"][str(seeds[0])]["update"])
    budgets = logged[logged % every == 0]
    orders = np.zeros((len(seeds), len(budgets)), dtype=bool)
    explores = np.zeros_like(orders)
    for j, b in enumerate(budgets):
        got = outcomes(data, int(b))
        orders[:, j] = [fig3.seed_orders_maze(got[s][0]) for s in seeds]
        explores[:, j] = [fig3.seed_explores_maze(got[s][1]) for s in seeds]
    bounds = np.array([V.wilson(int(k), len(seeds)) for k in orders.sum(0)])
    return dict(updates=budgets, rate=orders.mean(0), low=bounds[:, 0], high=bounds[:, 1], orders=orders,
                explores=explores, seeds=seeds)


def decided_from(curve: dict, threshold: float = V.MOST) -> int | None:
    """The first update from which the rate's interval stays above ``threshold`` to the end of the
    study (Figure 3 reproduces at every budget from there on), or None."""
    above = curve["low"] > threshold
    if not above[-1]:
        return None
    last_below = np.flatnonzero(~above)
    return int(curve["updates"][0 if last_below.size == 0 else last_below[-1] + 1])


def at_budget(study: dict, maze: str, budget: int) -> str:
    """One sentence on ``maze`` at ``budget`` updates from the study files: per kernels, how many of the
    seeds order the maze (main check) with its interval, and where the files come from; '' without files."""
    parts = []
    for (m, kernels), data in sorted(study.items()):
        logged = next(iter(data["histories"].values()))["update"]
        if m != maze or budget not in logged:  # a budget the study did not log (smoke's 4 updates)
            continue
        seeds = sorted(int(s) for s in data["histories"])
        v = group_verdict(data, budget, seeds)
        parts.append(f"{kernels} kernels {v.describe()}, failure rate {1 - v.estimate:.0%} (commit "
                     f"`{data['git_commit'][:7]}`, {data['machine']})")
    return "" if not parts else f"in the stability study at {budget:,} updates: " + "; ".join(parts)


# --- every gridworld verdict's main check on other seeds and kernels (verdict_stability.py --verdicts) -----
def load_verdicts(folder: str | Path) -> dict:
    """{(seeds, kernels): the file's dict} of every ``verdicts-seeds-<first>-<last>-<kernels>.json`` in
    ``folder``, ``seeds`` as ``"seeds 5-9"``; each check's verdict as a :class:`~.verdict.Verdict`."""
    out = {}
    for path in sorted(Path(folder).glob("verdicts-seeds-*.json")):
        data = json.loads(path.read_text())
        for fig in data["figures"].values():
            fig["checks"] = {k: _verdict(v) for k, v in fig["checks"].items()}
        out[f"seeds {data['seeds'][0]}-{data['seeds'][-1]}", data["kernels"]] = data
    return out


def _verdict(d: dict) -> V.Verdict:
    from dataclasses import fields

    return V.Verdict(**{f.name: d[f.name] for f in fields(V.Verdict)})


def _inside(a: dict, b: dict) -> bool | None:
    """Check by check, each estimate inside the other's interval; None when a check has no interval (one
    seed)."""
    if any(not np.isfinite(v.low) for fig in (a, b) for v in fig["checks"].values()):
        return None
    return all(a["checks"][k].low <= b["checks"][k].estimate <= a["checks"][k].high
               and b["checks"][k].low <= a["checks"][k].estimate <= b["checks"][k].high
               for k in a["checks"] if k in b["checks"])


def verdict_pairs(studies: dict) -> list[tuple]:
    """The variations the study compares: the same kernels on two sets of seeds, and the same seeds
    under two kernels: [((seeds, kernels), (seeds, kernels))]."""
    keys = sorted(studies)
    return [(a, b) for i, a in enumerate(keys) for b in keys[i + 1:] if (a[0] == b[0]) != (a[1] == b[1])]


def verdict_agreement(studies: dict) -> list[dict]:
    """Per figure and pair of variations (:func:`verdict_pairs`) that both hold it: {figure, a, b,
    classes (a's, b's), same_class, inside (each check's estimate inside the other's interval, None without
    an interval), agree (both), decided (both classes decided: an agreement of two inconclusive verdicts
    decides nothing)}."""
    from .main_checks import FIGURES

    out = []
    held = {f for d in studies.values() for f in d["figures"]}
    for fig in [f for f in FIGURES if f in held]:
        for a, b in verdict_pairs(studies):
            fa, fb = studies[a]["figures"].get(fig), studies[b]["figures"].get(fig)
            if fa is not None and fb is not None:
                same, inside = fa["status"] == fb["status"], _inside(fa, fb)
                out.append(dict(figure=fig, a=a, b=b, classes=(fa["status"], fb["status"]), same_class=same,
                                inside=inside, agree=None if inside is None else same and inside,
                                decided=V.INCONCLUSIVE not in (fa["status"], fb["status"])))
    return out


def study_verdict(figure: str, budget: str, folder: str | Path | None = None, build: dict | None = None) -> dict | None:
    """``figure``'s main check over the runs of the verdict study at ``budget`` (the seeds of every file,
    under every kernels, joined: :func:`erl_lite.evaluate.main_checks.pooled`), or None without one.

    ``build`` ({"per_seed": the chapter's per-seed numbers, "seeds": its seeds, "kernels": its
    :func:`erl_lite.runs.kernels`}) joins this build's own runs, and leaves out the study files that hold
    one of its seeds under the same kernels (the same runs, which would count twice).
    Returns {status, checks {check: Verdict}, variations (words), source (folder, commits, machine)}."""
    from ..experiments import results_dir
    from .main_checks import pooled

    if folder is None:
        folder = results_dir() / "stability" if results_dir() is not None else None
    if folder is None or not Path(folder).is_dir():
        return None
    held = [(key, d) for key, d in sorted(load_verdicts(folder).items())
            if d.get("budget") == budget and figure in d["figures"]]
    if build is not None:
        held = [(key, d) for key, d in held
                if d["kernels"] != build["kernels"] or not set(d["seeds"]) & set(build["seeds"])]
    if not held:
        return None
    files = [d for _, d in held]
    if build is not None:
        files.append({"figures": {figure: {"per_seed": build["per_seed"]}}})
    status, checks, _ = pooled(files, figure)
    figs = [d["figures"][figure] for _, d in held]
    commits = ", ".join(f"`{c}`" for c in sorted({f["git_commit"][:7] for f in figs}))
    machines = "; ".join(sorted({f["machine"] for f in figs}))
    variations = ", ".join(f"{s} under {k} kernels" for (s, k), _ in held)
    if build is not None:
        variations = f"this build's seeds {_span(build['seeds'])} under {build['kernels']} kernels, " + variations
    return dict(status=status, checks=checks, variations=variations,
                source=f"read from `results/stability` ({', '.join(f'{s} under {k}' for (s, k), _ in held)}; "
                       f"commit {commits}, {machines})")


def _span(seeds) -> str:
    seeds = sorted(seeds)
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def with_this_build(studies: dict, records: dict, budget: str) -> dict:
    """``studies`` (:func:`load_verdicts`) with this build's own runs as one more variation, read from the
    scoreboard's ``records`` at ``budget`` (:func:`erl_lite.scoreboard.load_records`: each chapter's
    per-seed numbers of its main check): keyed
    ``(seeds, kernels)`` like a study file and flagged ``this_build``, in place of a study file of the same
    seeds and kernels (the same runs). Unchanged when no record holds per-seed numbers, or when the study
    files were made at another budget (a smoke build's seconds of training beside the book's runs)."""
    from .main_checks import from_per_seed

    if any(d.get("budget") != budget for d in studies.values()):
        return studies
    figures, seeds, kernels = {}, set(), None
    for rec in records.values():
        build = rec.get("build")
        if not rec.get("study") or not build:
            continue
        status, checks = from_per_seed(rec["study"], build["per_seed"])
        figures[rec["study"]] = dict(status=status, checks=checks, per_seed=build["per_seed"],
                                     git_commit="this build", machine="this machine", wall_s=0.0)
        seeds |= set(build["seeds"])
        kernels = build["kernels"]
    if not figures:
        return studies
    key = (f"seeds {_span(seeds)}", kernels)
    out = {k: v for k, v in studies.items() if k != key}
    out[key] = dict(seeds=sorted(seeds), kernels=kernels, budget=budget, figures=figures, this_build=True)
    return out
