"""The reproduction scoreboard: one row per claim of the paper, recorded by the chapter that tests it.

Each chapter that tests a claim computes a status from its own numbers and calls
:func:`record`, which displays the verdict and writes it, with the numbers it rests
on, to the run store (``$ERL_RUN_DIR/scoreboard/<budget>/<claim>.json``). The
closing chapter calls :func:`table`, which gathers the records of one budget into a
Markdown table; nothing in it is typed by hand. A claim no chapter has recorded at
that budget says so, and which chapter would record it.

Statuses, from the numbers: ``reproduces``, ``does not reproduce`` and ``inconclusive``
(at the seeds it was measured on) from a per-seed statistic and its interval over seeds
(:mod:`erl_lite.evaluate.verdict`), or, for a claim measured without seeds to vary (an average over
many thousands of walkers), from its checks (:func:`all_hold`); and ``not tested`` (no chapter tests it
yet). There is no "partly": a claim whose main check fails does not reproduce, whatever else holds. A record says its seeds, its interval and where its numbers come from (computed in
this build, or read from ``results/`` with their commit and machine).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from .config import get_budget
from .runs import default_root, write_json

STATUSES = ("reproduces", "inconclusive", "does not reproduce", "not tested")
STATUS_MARKS = {"reproduces": "yes", "inconclusive": "inconclusive", "does not reproduce": "no",
                "not tested": "not tested"}
COMPUTED = "computed in this build"


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and the chapter (docname under ``book/``) that tests it."""

    label: str
    claim: str
    chapter: str | None
    title: str = ""
    own: bool = False
    """the book's own question (a later baseline, a simpler body), not a claim of the paper"""


CLAIMS: dict[str, Claim] = {
    "sqrt_coverage": Claim("Sec. 1, 3", "a random walk's reach from $s_0$ grows as $\\sqrt{n}$; the non-uniform "
                           "prior's data piles up near $s_0$", "01_nonuniform_prior", "The non-uniform prior"),
    "prior_damage": Claim("Sec. 3", "contrastive and Laplacian representations learned from random walks lose "
                          "the far part of the maze in the non-uniform prior", "02_contrastive",
                          "Representations from contrastive losses"),
    "allo": Claim("Baseline: ALLO", "ALLO (Gomez et al., 2024) recovers the Laplacian's eigenvectors one by one, "
                  "in order, and their eigenvalues, from the same random walks as Lap-rep "
                  "(uniform prior; not a claim of the paper: a later baseline)", "02_contrastive",
                  "Representations from contrastive losses", own=True),
    "fig3": Claim("Figure 3", "Algorithm 1 explores from $s_0$ and its representation orders the states by "
                  "their distance from $s_0$ in all three mazes", "06_progression", "Progressive exploration"),
    "fig4": Claim("Figure 4", "as features of a linear critic, ours (non-uniform prior) beats Lap-rep in the same "
                  "prior and matches Lap-rep with the uniform prior", "08_evaluation", "Evaluating the representation"),
    "fig5": Claim("Figure 5", "for control, ours beats Lap-rep (non-uniform prior)", "08_evaluation",
                  "Evaluating the representation"),
    "allo_eval": Claim("Figures 4, 5 against ALLO", "ours (non-uniform prior) beats ALLO in the same prior, as a "
                       "linear critic's features and for control (not a claim of the paper: does its claim against "
                       "Lap-rep survive the later baseline?)", "08_evaluation", "Evaluating the representation",
                       own=True),
    "allo_shaping": Claim("Figure 7 against ALLO", "a reward from ours (non-uniform prior) guides the gridworld "
                          "agent to the goal better than one from ALLO in the same prior (not a claim of the "
                          "paper)", "10_reward_shaping", "Reward shaping", own=True),
    "fig6_pointmaze": Claim("Figure 6 (PointMaze)", "the representation of a continuous U-maze captures the U "
                            "(not in the paper: the book's simpler body)", "09_continuous", "Continuous control",
                            own=True),
    "fig6_antmaze": Claim("Figure 6 (AntMaze)", "the representation learned by the ant captures the U",
                          "09_continuous", "Continuous control"),
    "fig7": Claim("Figure 7 (gridworlds)", "a reward from distances in our representation guides an agent to a "
                  "goal behind a wall, where sparse, L2 and Lap-rep rewards fail", "10_reward_shaping",
                  "Reward shaping"),
    "fig7_pointmaze": Claim("Figure 7 (PointMaze)", "with a soft actor-critic in a continuous U, a reward from "
                            "distances in our representation guides the agent to the goal, where sparse, L2 and "
                            "Lap-rep rewards fail (the paper's panel is AntMaze)", "10_reward_shaping_continuous",
                            "Reward shaping in continuous control", own=True),
    "fig7_antmaze": Claim("Figure 7 (AntMaze)", "the paper's own panel: SAC with a reward from distances in our "
                          "representation reaches the goal behind the wall, where sparse, L2 and Lap-rep rewards "
                          "fail", "10_reward_shaping_continuous", "Reward shaping in continuous control"),
    "fig8": Claim("Figure 8 (gridworlds)", "our skills reach the goal under a sparse reward, Deep Covering "
                  "Options do not", "11_skills_vs_options", "Skills against Deep Covering Options"),
    "fig8_pointmaze": Claim("Figure 8 (PointMaze)", "in a continuous U, a high-level policy over our frozen skills "
                            "reaches the goal under a sparse reward, one over Deep Covering Options (DDPG) does not "
                            "(the paper's panel is AntMaze)", "11_skills_vs_options_continuous",
                            "Skills against options in continuous control", own=True),
    "fig8_antmaze": Claim("Figure 8 (AntMaze)", "a high-level policy over our frozen AntMaze skills reaches the goal "
                          "under a sparse reward, Deep Covering Options do not", "11_skills_vs_options_continuous",
                          "Skills against options in continuous control"),
    "fig9": Claim("Figure 9", "without the boredom term (non-uniform prior) exploration stops short and the "
                  "representation stays incomplete", "07_ablations", "Ablations"),
    "fig10": Claim("Figure 10", "without the boredom term (uniform prior) the representation is less "
                   "dynamics-aware", "07_ablations", "Ablations"),
    "appendix_c": Claim("Appendix C", "early skills act like random walks in eq. (5), so their trajectories "
                        "first attract and then repel (the switching utility)", "07_ablations", "Ablations"),
}


def all_hold(checks) -> str:
    """The class of a claim measured without seeds to vary (an average over many thousands of walkers,
    no interval over runs): ``reproduces`` if every check holds, else ``does not reproduce``."""
    checks = [bool(c) for c in checks]
    if not checks:
        raise ValueError("all_hold needs at least one check")
    return "reproduces" if all(checks) else "does not reproduce"


def stored_source(*folders: str) -> str:
    """Where a record's numbers come from when they are read from ``results/<folder>``: the folders, with
    the commit, the machine and the date of each one's last segment (its ``provenance.json``)."""
    from .experiments import results_dir

    root, parts = results_dir(), []
    for folder in folders:
        path = None if root is None else root / folder / "provenance.json"
        if path is None or not path.is_file():
            parts.append(f"`results/{folder}` (no provenance)")
            continue
        seg = json.loads(path.read_text())["segments"][-1]
        machine = seg.get("machine", {})
        where = (f"{machine.get('processor', '?')}, {machine.get('cores', '?')} cores" if isinstance(machine, dict)
                 else str(machine))
        parts.append(f"read from `results/{folder}` (commit `{str(seg.get('git_commit'))[:7]}`, {where}, "
                     f"{str(seg.get('started_utc', ''))[:10]})")
    return "; ".join(parts)


def scoreboard_dir(budget: str | None = None) -> Path:
    """Where the records of ``budget`` live: ``<run store>/scoreboard/<budget>``."""
    return default_root() / "scoreboard" / get_budget(budget)


def record(claim: str, status: str, measured: str, budget: str | None = None, *, seeds: str = "",
           interval: str = "", source: str = COMPUTED, study: str | None = None, per_seed: dict | None = None,
           study_seeds=None):
    """Record a chapter's verdict on ``claim`` and return it as Markdown to display.

    With ``study`` (a figure of :data:`erl_lite.evaluate.main_checks.FIGURES`) and a verdict study of that
    figure at this budget in ``results/stability`` (:func:`erl_lite.evaluate.stability.study_verdict`), the
    row's status is the check over this build's runs (``per_seed``, :func:`erl_lite.evaluate.main_checks.from_per_seed`'s
    input, on ``study_seeds``, default :data:`erl_lite.progression.SEEDS`) and the study's other runs
    together (more seeds and both CPU kernels than a build can train), and the chapter's own verdict on
    this build's seeds follows it in the row.

    Args:
        claim: a key of :data:`CLAIMS`.
        status: one of :data:`STATUSES`, computed from the numbers (:mod:`erl_lite.evaluate.verdict`,
            or :func:`all_hold`).
        measured: the numbers the status rests on, in words (Markdown).
        seeds: the seeds of the main check, in words ("0-2 per maze").
        interval: the main check's estimate and interval, in words.
        source: where the numbers come from (:data:`COMPUTED`, or the ``results/`` folder, commit and machine).
        study: the figure whose stored verdict study decides the row, if any.
        per_seed: this build's per-seed numbers of that figure's main check.
    """
    from IPython.display import Markdown

    if claim not in CLAIMS:
        raise ValueError(f"unknown claim {claim!r}; known: {', '.join(CLAIMS)}")
    if status not in STATUSES:
        raise ValueError(f"unknown status {status!r}; one of: {', '.join(STATUSES)}")
    budget = get_budget(budget)
    got, build = None, None
    if study is not None:
        from .evaluate.stability import study_verdict
        from .progression import SEEDS
        from .runs import kernels

        build = None if per_seed is None else dict(
            per_seed=per_seed, kernels=kernels(), seeds=[int(x) for x in (SEEDS if study_seeds is None else study_seeds)])
        got = study_verdict(study, budget, build=build)
    if got is not None:
        measured = (f"Over {got['variations']}: {got['status']}; "
                    + "; ".join(f"{_check_name(k)} {v.describe()}" for k, v in got["checks"].items())
                    + f". This build's own seeds: {status}. " + measured)
        seeds = f"stability study ({got['variations']}); this build: {seeds}" if seeds else seeds
        source = f"{got['source']}; this build's own seeds: {source}"
        status = got["status"]
    scoreboard_dir(budget).mkdir(parents=True, exist_ok=True)
    write_json(scoreboard_dir(budget) / f"{claim}.json",
               dict(claim=claim, status=status, measured=measured, budget=budget, seeds=seeds, interval=interval,
                    source=source, study=study, build=build,
                    chapter=CLAIMS[claim].chapter, recorded_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())))
    return Markdown(f"**Scoreboard, {CLAIMS[claim].label}: {status}.** {measured}")


def _check_name(key: str) -> str:
    """A main check's key ("fourrooms: erl-dense vs sparse") with the maze's title ("4-rooms: ...")."""
    from .figures.style import MAZE_TITLES

    maze, _, rest = key.partition(":")
    return MAZE_TITLES.get(maze, maze) + (":" + rest if rest else "")


def load_records(budget: str | None = None) -> dict[str, dict]:
    """{claim: record} of every claim recorded at ``budget``."""
    folder = scoreboard_dir(budget)
    out = {}
    for claim in CLAIMS:
        path = folder / f"{claim}.json"
        if path.is_file():
            out[claim] = json.loads(path.read_text())
    return out


def _entries(budget: str | None, own: bool) -> list[tuple]:
    """(claim, verdict mark, seeds and interval, what we measured, where from) of every claim of ``own``."""
    records = load_records(budget)
    out = []
    for key, c in CLAIMS.items():
        if c.own != own:
            continue
        if key in records:
            r = records[key]
            verdict, measured = STATUS_MARKS[r["status"]], r["measured"]
            spread = "; ".join(x for x in (r.get("seeds", ""), r.get("interval", "")) if x) or "not given"
            source = r.get("source", "") or COMPUTED
        elif c.chapter is None:
            verdict, measured, spread, source = STATUS_MARKS["not tested"], "no chapter tests this claim yet", "", ""
        else:
            verdict, measured = "not recorded", f"execute the chapter at the `{get_budget(budget)}` budget"
            spread = source = ""
        out.append((c, verdict, spread, measured, source))
    return out


def table(budget: str | None = None, own: bool = False) -> str:
    """The scoreboard of ``budget`` as a Markdown table to read at a glance, one row per claim of
    :data:`CLAIMS` in the paper's order (the paper's claims, or with ``own`` the book's own questions): the
    claim, the verdict and the chapter; what each verdict rests on is :func:`details`."""
    rows = ["| paper | claim | reproduces? | chapter |", "|---|---|---|---|"]
    for c, verdict, *_ in _entries(budget, own):
        link = f"{{doc}}`{c.title} <{c.chapter}>`" if c.chapter else "none yet"
        cells = [c.label, c.claim, f"**{verdict}**", link]
        rows.append("| " + " | ".join(x.replace("|", "/") for x in cells) + " |")
    return "\n".join(rows)


def details(budget: str | None = None, own: bool = False) -> str:
    """What each verdict of :func:`table` rests on, claim by claim, as Markdown: the numbers measured, the
    seeds and the interval, and where the numbers come from (this build, or ``results/`` with commit and
    machine)."""
    out = []
    for c, verdict, spread, measured, source in _entries(budget, own):
        out.append(f"**{c.label}: {verdict}.** {measured}")
        if spread or source:
            out.append(f"*Seeds and interval:* {spread or 'not given'}. *From:* {source or 'not given'}.")
        out.append("")
    return "\n".join(out)


def chapter_results(chapter: str, budget: str | None = None) -> str:
    """The records of ``chapter``'s claims at ``budget`` as Markdown bullets (for its summary)."""
    records = load_records(budget)
    lines = [f"* **{c.label}: {STATUS_MARKS[records[k]['status']]}.** {records[k]['measured']}"
             for k, c in CLAIMS.items() if c.chapter == chapter and k in records]
    if not lines:
        raise ValueError(f"no record of chapter {chapter!r} at the {get_budget(budget)} budget")
    return f"In numbers, at the `{get_budget(budget)}` budget (the book's scoreboard rows):\n\n" + "\n".join(lines)


def counts(budget: str | None = None, own: bool = False) -> dict[str, int]:
    """{status: number of claims} at ``budget`` (claims without a chapter count as not tested): the paper's
    claims, or (``own``) the book's own questions."""
    records = load_records(budget)
    out = dict.fromkeys(STATUSES, 0)
    for key, c in CLAIMS.items():
        if c.own != own:
            continue
        if key in records:
            out[records[key]["status"]] += 1
        elif c.chapter is None:
            out["not tested"] += 1
    return out
