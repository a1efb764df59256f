"""PointMaze physics throughput: control steps per second of three ways to step the same points.

    python benchmarks/pointmaze_throughput.py [--points 32] [--steps 400] [--repeats 3]

1. the gymnasium-robotics env (``PointMaze_UMaze-v3``) in a Python loop, one point;
2. ``PointEnv.step``'s work done point by point (clip the velocity, ``mj_forward``, clip the
   action, ``mj_step``): how :class:`erl_lite.envs.pointmaze.BatchedPoints` stepped before;
3. :class:`~erl_lite.envs.pointmaze.BatchedPoints`: both clips once for all N points, then one
   ``mj_step`` per point (the same states, bit for bit: ``tests/test_pointmaze.py``).

Every way steps from s0 with the same random forces; each is timed ``--repeats`` times, the best
kept. Prints point-steps per second and the ratios against way 2. A script, not a test: timings vary.
"""
from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from erl_lite.envs.pointmaze import MAX_SPEED, BatchedPoints, make_gym_env


def per_point(points: BatchedPoints, ctrl: np.ndarray) -> None:
    """One control step of every point, all of ``PointEnv.step``'s work done point by point."""
    for i, d in enumerate(points.datas):
        np.clip(d.qvel, -MAX_SPEED, MAX_SPEED, out=d.qvel)
        mujoco.mj_forward(points.model, d)
        d.ctrl[:] = np.clip(ctrl[i], -1.0, 1.0)
        mujoco.mj_step(points.model, d, points.frame_skip)
        points._qpos[i], points._qvel[i] = d.qpos, d.qvel


def rate(step, num_points: int, num_steps: int, repeats: int) -> float:
    """Best point-steps per second of ``step(t)`` called for t = 0 .. num_steps - 1."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t in range(num_steps):
            step(t)
        best = max(best, num_points * num_steps / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=32)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    N, T = args.points, args.steps
    rng = np.random.default_rng(0)
    forces = rng.uniform(-1.0, 1.0, size=(T, N, 2))

    env = make_gym_env()
    env.reset(seed=0)
    gym_rate = rate(lambda t: env.step(forces[t, 0].astype(np.float32)), 1, T, args.repeats)
    env.close()
    old = BatchedPoints(N)
    old_rate = rate(lambda t: per_point(old, forces[t]), N, T, args.repeats)
    new = BatchedPoints(N)
    new_rate = rate(lambda t: new.step(forces[t]), N, T, args.repeats)
    print(f"{N} points x {T} control steps, best of {args.repeats}; point-steps per second:")
    print(f"  gymnasium-robotics env, one point:   {gym_rate:10.0f}  ({gym_rate / old_rate:.2f}x way 2)")
    print(f"  PointEnv.step's work point by point: {old_rate:10.0f}  (1.00x)")
    print(f"  BatchedPoints.step:                  {new_rate:10.0f}  ({new_rate / old_rate:.2f}x way 2)")


if __name__ == "__main__":
    main()
