"""Records of runs made outside the book, shipped as package data in ``erl_lite/data/``.

* ``erl_tuning/``: the tuning sweep of Algorithm 1 at the book budget that chose
  the defaults' departures (``sweep.json``: each run's command, config and final
  metrics) and the extra layouts it ran on (``spiral``, ``zigzag``, ``tworooms``);
* ``heldout/``: layouts written after the defaults were fixed, never used for
  tuning (``branches``, ``threerooms``), and their runs (``runs.json``).

The files are found through :mod:`importlib.resources`, so they load from an
installed package as from a checkout. The boredom chapter
(``book/05_boredom``) prints :func:`sweep_table`.
"""
from __future__ import annotations

import json
from importlib import resources
from typing import TYPE_CHECKING

from .config import MAZE_PRESETS
from .envs.gridworld import GridWorld

RECORD_FILES = {"erl_tuning": "sweep.json", "heldout": "runs.json"}  # record -> its JSON file
MAZES = ("umaze", "tmaze", "fourrooms")  # the sweep's built-in mazes

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable


def data_dir(record: str) -> Traversable:
    """The package-data directory of ``record`` (``erl_tuning`` or ``heldout``)."""
    if record not in RECORD_FILES:
        raise ValueError(f"unknown record {record!r}; known records: {', '.join(RECORD_FILES)}")
    return resources.files("erl_lite") / "data" / record


def load_record(record: str) -> dict:
    """The JSON of ``record``: ``description``, ``machine``, ``trainer_commit``, ``date``, ``runs`` (list of dicts)."""
    return json.loads((data_dir(record) / RECORD_FILES[record]).read_text())


def layout(name: str) -> GridWorld:
    """A stored layout by name (``spiral``, ``zigzag``, ``tworooms``, ``branches``, ``threerooms``)."""
    for record in RECORD_FILES:
        path = data_dir(record) / f"{name}.txt"
        if path.is_file():
            return GridWorld.from_ascii(path.read_text(), name=name)
    known = sorted(p.name[:-4] for r in RECORD_FILES for p in data_dir(r).iterdir() if p.name.endswith(".txt"))
    raise ValueError(f"unknown layout {name!r}; stored layouts: {', '.join(known)}")


def sweep_setting(run: dict, cfg) -> str | None:
    """The setting of one sweep run, e.g. ``"2K, boredom_scale 0.1"``, or None if it is not one the chapter compares.

    Compared: non-uniform prior runs on the built-in mazes with squared boredom
    steps, ``cfg``'s ``entropy_hi`` and ``hi_reward_scale``, the maze's
    ``p_rw`` and ``p_reset`` of :data:`~erl_lite.config.MAZE_PRESETS`, and a
    horizon of the paper's K (``MAZE_PRESETS``) or 2K; they differ in K and in
    the boredom term (``beta'=0`` or the boredom scale).

    Args:
        run: one row of ``load_record("erl_tuning")["runs"]`` (``env``, ``config``, ...).
        cfg: the config whose ``entropy_hi`` and ``hi_reward_scale`` the runs must have.
    """
    c, maze = run["config"], run["env"]
    if maze not in MAZES or c["prior"] != "nonuniform" or c["entropy_hi"] != cfg.entropy_hi \
            or c["boredom_norm"] != "sq" or c["hi_reward_scale"] != cfg.hi_reward_scale \
            or c["p_rw"] != MAZE_PRESETS[maze]["p_rw"] or c["p_reset"] != MAZE_PRESETS[maze]["p_reset"]:
        return None
    paper_K = MAZE_PRESETS[maze]["horizon"]
    K = "paper K" if c["horizon"] == paper_K else ("2K" if c["horizon"] == 2 * paper_K else None)
    if K is None:
        return None
    bored = "beta'=0" if c["boredom_weight"] == 0 else f"boredom_scale {c['boredom_scale']:g}"
    return f"{K}, {bored}"


def sweep_table(record: dict, cfg) -> dict:
    """The compared runs of the sweep, ``{(setting, maze): {seed: run}}`` (settings of :func:`sweep_setting`)."""
    table: dict = {}
    for run in record["runs"]:
        key = sweep_setting(run, cfg)
        if key is not None:
            table.setdefault((key, run["env"]), {})[run["seed"]] = run
    return table
