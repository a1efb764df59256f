"""SAC throughput on the PointMaze goal task: environment steps per second, by setting, as ratios.

    python benchmarks/sac_throughput.py [--steps 2000] [--warmup 300] [--out FILE.json]

stable-baselines3's SAC (the agent of Figure 7's PointMaze panel, :mod:`erl_lite.evaluate.shaping_sac`)
on :class:`erl_lite.envs.pointmaze_env.PointMazeEnv` with the L2 reward, one torch thread, in this
process, one setting after the other:

1. 1 env, 256 x 256 networks (SB3's default), 1 gradient step per env step;
2. 1 env, 64 x 64, 1 gradient step per env step;
3. 8 envs (DummyVecEnv), 64 x 64, 8 gradient steps per vector step (1 per env step);
4. 8 envs, 64 x 64, 1 gradient step per vector step (1/8 per env step);
5. 1 env, 64 x 64, 1 gradient step every 4 env steps (``train_freq=4``);
6. the env alone (random actions, no agent): the ceiling.

``--ant`` times instead setting 5 on the PointMaze, then the AntMaze goal task
(:class:`erl_lite.envs.antmaze_env.AntMazeEnv`, the agent of Figure 7's AntMaze panel) at one
gradient step per 4 env steps three ways: 1 env with ``train_freq=4``, 4 envs with 1 gradient
step per vector step, 8 envs with 2: what SAC costs in the AntMaze, as ratios to the PointMaze.

Each setting learns ``--warmup`` steps (past ``learning_starts``), then is timed over ``--steps`` more;
the table gives steps/s and the ratio to setting 1, all from this one run (the machine may be shared,
so compare the ratios, not the absolute rates, between runs). ``--out`` also writes the table as JSON
(the shaping chapter prints the one stored under ``results/pointmaze/shaping/``). A script, not a test:
timings vary.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch

from erl_lite.evaluate.shaping_sac import PositionPhi, SACConfig, make_env, make_sac

SETTINGS = (  # (label, n_envs, hidden, train_freq, gradient_steps)
    ("1 env, 256x256, 1 grad/step", 1, 256, 1, 1),
    ("1 env, 64x64, 1 grad/step", 1, 64, 1, 1),
    ("8 envs, 64x64, 8 grads/vector step (1 per env step)", 8, 64, 1, 8),
    ("8 envs, 64x64, 1 grad/vector step (1/8 per env step)", 8, 64, 1, 1),
    ("1 env, 64x64, train_freq 4 (1/4 grad per env step)", 1, 64, 4, 1),
)


def timed_rate(model, steps: int, warmup: int) -> float:
    """Environment steps per second of ``model.learn`` over ``steps`` steps, after ``warmup`` steps of it."""
    model.learn(warmup)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def sac_rate(n_envs: int, hidden: int, train_freq: int, gradient_steps: int, steps: int, warmup: int,
             maze: str = "pointmaze") -> float:
    """Environment steps per second of SB3's SAC in one setting, after ``warmup`` steps of learning."""
    from stable_baselines3.common.env_util import make_vec_env

    cfg = SACConfig(maze=maze, variant="l2", total_steps=warmup + steps, hidden=hidden, n_envs=n_envs,
                    train_freq=train_freq, gradient_steps=gradient_steps, learning_starts=100)
    venv = make_vec_env(lambda: make_env(cfg, PositionPhi()), n_envs=n_envs, seed=0)
    rate = timed_rate(make_sac(cfg, venv), steps, warmup)
    venv.close()
    return rate


ANT_SETTINGS = (  # (label, n_envs, hidden, train_freq, gradient_steps): 1/4 gradient step per env step
    ("AntMaze, 1 env, 64x64, train_freq 4", 1, 64, 4, 1),
    ("AntMaze, 4 envs, 64x64, 1 grad/vector step", 4, 64, 1, 1),
    ("AntMaze, 8 envs, 64x64, 2 grads/vector step", 8, 64, 1, 2),
)


def env_rate(steps: int) -> float:
    """Steps per second of the wrapped env alone, random actions."""
    env = make_env(SACConfig(variant="l2"), PositionPhi())
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="timed environment steps per setting")
    parser.add_argument("--warmup", type=int, default=300, help="learning steps before the timing")
    parser.add_argument("--out", metavar="FILE", help="also write the table as JSON")
    parser.add_argument("--ant", action="store_true", help="time setting 5 on the PointMaze and on Ant-v5 only")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
               f"torch {torch.__version__}, 1 torch thread")
    print(f"machine: {machine}; {args.steps} timed steps per setting")
    settings = [(*row, "pointmaze") for row in (SETTINGS[4:] if args.ant else SETTINGS)]
    if args.ant:
        settings += [(*row, "antmaze") for row in ANT_SETTINGS]
    rows = [dict(setting=label, maze=maze, n_envs=n, hidden=h, grad_steps_per_env_step=g / (f * n),
                 steps_per_s=sac_rate(n, h, f, g, args.steps, args.warmup, maze))
            for label, n, h, f, g, maze in settings]
    if not args.ant:
        rows.append(dict(setting="env alone, random actions (no agent)", n_envs=1, hidden=0,
                         grad_steps_per_env_step=0.0, steps_per_s=env_rate(10 * args.steps)))
    base = rows[0]["steps_per_s"]
    print(f"{'setting':58s} {'env steps/s':>12s} {'x first row':>12s}")
    for r in rows:
        r["ratio"] = r["steps_per_s"] / base
        print(f"{r['setting']:58s} {r['steps_per_s']:12.0f} {r['ratio']:12.2f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(machine=machine, date=time.strftime("%Y-%m-%d"), timed_steps=args.steps,
                           warmup=args.warmup, load_average=os.getloadavg(), rows=rows), f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
