"""The command line: ``python -m erl_lite --help``."""
from __future__ import annotations

import argparse
import sys

from .envs.gridworld import MAP_NAMES, GridWorld
from .provenance import git_commit, machine


def _load_maze(args) -> GridWorld:
    if args.layout is not None:
        return GridWorld.from_file(args.layout)
    if args.name is None:
        raise ValueError(f"give a maze name ({', '.join(MAP_NAMES)}) or --layout FILE")
    return GridWorld.from_name(args.name)


def cmd_maze(args) -> int:
    """Print a maze, its size and the furthest BFS distance from s0."""
    env = _load_maze(args)
    dist = env.distances(env.start)
    print(env.render())
    print(f"maze: {env.name}")
    print(f"size: {env.shape[0]} rows x {env.shape[1]} cols, {env.n_states} free cells")
    r, c = env.cells[env.start]
    print(f"s0: state {env.start} at (row {r}, col {c})")
    if env.goal is not None:
        r, c = env.cells[env.goal]
        print(f"goal: state {env.goal} at (row {r}, col {c}), {dist[env.goal]} steps from s0")
    far = int(dist.argmax())
    r, c = env.cells[far]
    print(f"furthest from s0: {int(dist.max())} steps (state {far} at row {r}, col {c})")
    return 0


METHODS = ("erl", "laprep", "allo")
ENVS = (*MAP_NAMES, "pointmaze", "antmaze")


def parse_seed_list(text: str) -> tuple[int, ...]:
    """``--seeds A,B,..`` as a tuple of integers (a one-line error otherwise)."""
    try:
        return tuple(int(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"--seeds takes comma-separated integers, got {text!r}") from None


def cmd_train(args) -> int:
    """Train a representation and write the five result files into --out.

    An ERL run checkpoints into ``--out`` (``checkpoint.pt``) and writes its files there at every
    checkpoint, so an interrupted run shows where it got to; the same command resumes it.
    ``provenance.json`` records every segment (command, commit, machine, wall time, updates); a Lap-rep or
    ALLO run has one.
    """
    import json
    import time
    from datetime import datetime, timezone
    from pathlib import Path

    from . import config as C
    from .runs import save_result, write_json

    # --- resolve and check everything before anything is written
    if (args.env is None) == (args.layout is None):
        raise ValueError("give exactly one of --env NAME or --layout FILE")
    if args.layout is not None:
        if not Path(args.layout).is_file():
            raise FileNotFoundError(f"layout file not found: {args.layout}")
        GridWorld.from_file(args.layout)  # a bad map fails here, with its own message
        env = str(Path(args.layout).resolve())
    else:
        if args.env not in ENVS:
            raise ValueError(f"unknown maze {args.env!r}; known mazes: {', '.join(ENVS)}")
        env = args.env
    if args.method != "erl" and env in C.MUJOCO_ENVS:
        raise ValueError(f"--env {env} trains ERL only, got --method {args.method}")
    budget = C.get_budget(args.budget)
    from .experiments import PRESETS

    cfg = PRESETS[args.method](env, budget, prior=args.prior, seed=args.seed)
    cfg = C.replace(cfg, **C.parse_overrides(cfg, args.set or []))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a directory")
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")

    if args.seeds is not None:
        return train_seeds_together(args, cfg, budget, out)

    # --- train (resuming from DIR/checkpoint.pt if a killed run left one), then write the files
    from .experiments import run_meta, train

    command = " ".join(["python -m erl_lite", *args.argv])
    meta = run_meta(args.method, budget, cfg, command)
    commit, dirty = git_commit()
    prov_path = out / "provenance.json"
    checkpoint, kwargs = None, {}
    segments = []
    created = not out.exists()
    if args.method == "erl":
        out.mkdir(parents=True, exist_ok=True)
        checkpoint = out / "checkpoint.pt"
        if checkpoint.is_file() and prov_path.is_file():
            segments = json.loads(prov_path.read_text()).get("segments", [])
        kwargs = dict(threads=args.threads, checkpoint_every=args.checkpoint_every)
    first = segments[-1]["updates_to"] if segments else 0
    segment = dict(command=command, git_commit=commit, uncommitted_package_changes=dirty,
                   started_utc=datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), machine=machine(),
                   threads=args.threads, updates_from=first, updates_to=first, wall_s=0.0, status="running")
    t0 = time.perf_counter()

    def provenance(status: str, updates: int) -> dict:
        segment.update(updates_to=updates, wall_s=time.perf_counter() - t0, status=status)
        return dict(segments=[*segments, segment], num_updates=cfg.num_updates, continue_with=command,
                    note="run the command in continue_with from the repository root to continue from "
                         "checkpoint.pt (it resumes exactly where the last segment stopped)")

    def on_checkpoint(updates: int, partial: dict) -> None:
        save_result(partial, out, meta)
        write_json(prov_path, provenance(f"in progress: {updates} of {cfg.num_updates} updates", updates))

    if args.method == "erl":
        kwargs["on_checkpoint"] = on_checkpoint
    try:
        result = train(args.method, cfg, progress=not args.quiet, checkpoint=checkpoint, **kwargs)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # stopped before its first checkpoint: leave nothing behind
        raise
    result["metrics"] = {**result["metrics"], "wall_s": result["metrics"].get("wall_s", time.perf_counter() - t0)}
    save_result(result, out, meta)
    write_json(prov_path, provenance("finished", cfg.num_updates))
    print(json.dumps({k: v for k, v in result["metrics"].items() if not isinstance(v, (list, dict))}))
    print(f"wrote {', '.join(sorted(p.name for p in out.iterdir()))} to {out}")
    return 0


def train_seeds_together(args, cfg, budget: str, out) -> int:
    """``train --seeds A,B,..``: the seeds of ``cfg`` trained together (:func:`erl_lite.experiments.train_together`:
    ERL by :func:`erl_lite.seeds_together.train_seeds`, Lap-rep and ALLO by :func:`erl_lite.laprep.fit_together`),
    each seed's five files (and its ``provenance.json``) written into ``--out/seed-<seed>``. No checkpoints."""
    import json
    import time
    from datetime import datetime, timezone

    from . import config as C
    from .experiments import run_meta, train_together
    from .runs import save_result, write_json

    seeds = list(parse_seed_list(args.seeds))
    if cfg.env in C.MUJOCO_ENVS:
        raise ValueError("--seeds trains on a gridworld (--env umaze|tmaze|fourrooms or --layout); "
                         f"{cfg.env} trains one seed at a time (--seed)")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds has a seed twice: {args.seeds}")
    cfgs = [C.replace(cfg, seed=s) for s in seeds]
    command = " ".join(["python -m erl_lite", *args.argv])
    metas = [run_meta(args.method, budget, c, command) for c in cfgs]  # a config that fails, fails before training
    commit, dirty = git_commit()
    started = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    t0 = time.perf_counter()
    results = train_together([args.method] * len(cfgs), cfgs, progress=not args.quiet)
    for s, result, meta in zip(seeds, results, metas):
        save_result(result, out / f"seed-{s}", meta)
        write_json(out / f"seed-{s}" / "provenance.json", dict(
            segments=[dict(command=command, git_commit=commit, uncommitted_package_changes=dirty, started_utc=started,
                           machine=machine(), threads=1, updates_from=0, updates_to=cfg.num_updates,
                           wall_s=time.perf_counter() - t0, status="finished",
                           trainer=f"erl_lite.experiments.train_together, seeds {seeds} together")],
            num_updates=cfg.num_updates))
        print(json.dumps({"seed": s, **{k: v for k, v in result["metrics"].items()
                                        if not isinstance(v, (list, dict))}}))
    print(f"wrote {', '.join(f'seed-{s}' for s in seeds)} to {out}")
    return 0


def cmd_figure(args) -> int:
    """Make paper figures: write DIR/<name>.png and DIR/<name>.json for each.

    The runs behind them that the run store is missing train through ``--executor``
    (local processes, or Ray tasks on the cluster at ``--address``).
    """
    from .executors import use
    from .figures import available, make

    known = available()
    if args.list:
        for name, description in known.items():
            print(f"{name:8s} {description}")
        return 0
    if not args.names:
        raise ValueError(f"name a figure ({', '.join(known)}), 'all', or --list")
    names = list(known) if args.names == ["all"] else args.names
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown figure(s) {', '.join(unknown)}; known figures: {', '.join(known)}")
    if args.out is None:
        raise ValueError("--out DIR is required")
    import matplotlib

    matplotlib.use("Agg")  # a terminal has no display; the notebooks keep their inline backend
    import matplotlib.pyplot as plt

    with use(args.executor, args.address):  # a bad choice (or no Ray installed) fails here, before any training
        for name in names:
            fig, _ = make(name, args.budget, args.out)
            plt.close(fig)
            print(f"wrote {args.out}/{name}.png and {args.out}/{name}.json")
    return 0


def cmd_shaping(args) -> int:
    """Train Figure 7's runs of a continuous maze (Lap-rep, the SAC reward-scale search, every seed) into --out."""
    from .evaluate.shaping_sac import run_cli

    command = " ".join(["python -m erl_lite", *args.argv])
    overrides = {}
    if args.variants:
        overrides["variants"] = tuple(v.strip() for v in args.variants.split(","))
    if args.seeds:
        seeds = parse_seed_list(args.seeds)
        overrides.update(seeds=seeds, search_seed=seeds[0])
    if args.scales:
        overrides["search_scales"] = tuple(float(x) for x in args.scales.split(","))
    if args.set:
        from . import config as C
        from .evaluate.shaping_sac import SACConfig

        overrides["agent"] = C.parse_overrides(SACConfig(maze=args.env), args.set)
    result = run_cli(args.budget, args.out, args.processes, args.search_only, command, args.env, **overrides)
    print("reward scales: " + ", ".join(f"{v} {s:g}" for v, s in result["scales"].items()))
    print(f"wrote {args.out} (provenance.json lists what this command trained)")
    return 0


def cmd_hierarchy(args) -> int:
    """Train Figure 8's MuJoCo runs (DCO options, high-level agents over frozen skills) into --out."""
    from .evaluate.hierarchy_mujoco import run_cli, verdicts

    command = " ".join(["python -m erl_lite", *args.argv])
    result = run_cli(args.env, args.budget, args.out, args.processes, command)
    for row in verdicts({args.env: result}):
        print(", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
    print(f"wrote {args.out} (provenance.json says how)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m erl_lite",
        description="Exploration-Driven Representation Learning (Erraqabi et al.) on gridworlds and MuJoCo mazes.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    maze = sub.add_parser("maze", help="print a maze, its size and the furthest BFS distance from s0")
    maze.add_argument("name", nargs="?", help=f"a built-in maze: {', '.join(MAP_NAMES)}")
    maze.add_argument("--layout", metavar="FILE", help="an ASCII map file (# wall, . free, S start, G goal)")
    maze.set_defaults(func=cmd_maze)

    train = sub.add_parser("train", help="train a representation (ERL, Lap-rep or ALLO) and write its files")
    train.add_argument("--method", choices=METHODS, default="erl",
                       help="erl (Algorithm 1), laprep (Wu et al. 2019) or allo (Gomez et al. 2024)")
    where = train.add_mutually_exclusive_group()
    where.add_argument("--env", help=f"a built-in maze: {', '.join(ENVS)} (the last two in MuJoCo, ERL only)")
    where.add_argument("--layout", metavar="FILE", help="an ASCII map file")
    train.add_argument("--prior", choices=("nonuniform", "uniform"), default="nonuniform")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--seeds", metavar="A,B,..", default=None,
                       help="a gridworld: train these seeds together, as the run store does (ERL: one batched "
                            "computation, erl_lite.seeds_together, not bit-identical to --seed, see its docstring; "
                            "Lap-rep and ALLO: one loop, erl_lite.laprep.fit_together, bit-identical to --seed); a "
                            "seed's result is the same bit for bit whatever seeds train beside it; each into "
                            "--out/seed-<seed>; replaces --seed")
    train.add_argument("--budget", choices=("smoke", "book", "paper"), default=None,
                       help="training length (default: $ERL_BUDGET, else book)")
    train.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a config field (repeatable), e.g. --set boredom_weight=0 --set dim=3")
    train.add_argument("--out", required=True, metavar="DIR",
                       help="directory for config.json, embedding.npy, snapshots.npz, history.json, metrics.json")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument("--threads", type=int, default=1,
                       help="threads that step the MuJoCo walkers (the result does not depend on it)")
    train.add_argument("--checkpoint-every", type=int, default=200, metavar="N",
                       help="updates between checkpoints (and partial result files) of an ERL run")
    train.set_defaults(func=cmd_train)

    figure = sub.add_parser("figure", help="make paper figures (PNG + the data behind them as JSON)")
    figure.add_argument("names", nargs="*", metavar="NAME", help="figure names (see --list), or 'all'")
    figure.add_argument("--list", action="store_true", help="name every figure the package can make")
    figure.add_argument("--budget", choices=("smoke", "book", "paper"), default=None,
                        help="training length of the runs behind the figure (default: $ERL_BUDGET, else book)")
    figure.add_argument("--out", metavar="DIR", help="directory for NAME.png and NAME.json")
    figure.add_argument("--executor", choices=("local", "ray"), default=None,
                        help="where missing runs train: local processes, or one Ray task each "
                             "(default: $ERL_EXECUTOR, else local)")
    figure.add_argument("--address", metavar="ADDR",
                        help="the Ray cluster, e.g. auto or HOST:6379 (default: $RAY_ADDRESS, else Ray on this "
                             "machine); the run store $ERL_RUN_DIR must be on storage every worker sees")
    figure.set_defaults(func=cmd_figure)

    shaping = sub.add_parser("shaping", help="train Figure 7's PointMaze or AntMaze runs (SAC on each reward) "
                                             "into a directory")
    shaping.add_argument("--env", choices=("pointmaze", "antmaze"), default="pointmaze",
                         help="the continuous maze (default pointmaze)")
    shaping.add_argument("--budget", choices=("smoke", "book", "paper"), default=None,
                         help="the runs' length (default: $ERL_BUDGET, else book)")
    shaping.add_argument("--out", required=True, metavar="DIR",
                         help="directory of the runs (the book's: results/<env>/shaping); finished runs are kept")
    shaping.add_argument("--processes", type=int, default=None, help="runs trained at a time (default: cores, <= 4)")
    shaping.add_argument("--search-only", action="store_true", help="stop after the reward-scale search")
    shaping.add_argument("--variants", metavar="A,B,..", help="only these reward variants (default: the budget's)")
    shaping.add_argument("--seeds", metavar="A,B,..", help="only these agent seeds; the first runs the scale search")
    shaping.add_argument("--scales", metavar="X,Y,..", help="the reward scales searched (one: no search)")
    shaping.add_argument("--set", action="append", metavar="KEY=VALUE",
                         help="override an SAC agent field (repeatable), e.g. --set total_steps=1000000")
    shaping.set_defaults(func=cmd_shaping)

    hier = sub.add_parser("hierarchy", help="train Figure 8's MuJoCo runs (DCO options and high-level "
                                            "policies over frozen skills) into a directory")
    hier.add_argument("--env", choices=("pointmaze", "antmaze"), default="pointmaze")
    hier.add_argument("--budget", choices=("smoke", "book", "paper"), default=None,
                      help="the runs' length (default: $ERL_BUDGET, else book)")
    hier.add_argument("--out", required=True, metavar="DIR",
                      help="directory of the runs (the book's: results/<env>/fig8); finished options are kept")
    hier.add_argument("--processes", type=int, default=1, help="DCO options trained at a time")
    hier.set_defaults(func=cmd_hierarchy)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
