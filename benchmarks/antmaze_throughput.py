"""AntMaze physics throughput: control steps per second of five ways to step the same model.

    python benchmarks/antmaze_throughput.py [--ants 32] [--steps 200] [--repeats 3] [--threads 2]

1. the gymnasium-robotics env (``AntMaze_UMaze-v5``, contact forces off) in a Python loop;
2. gymnasium's ``SyncVectorEnv`` of N such envs;
3. :class:`erl_lite.envs.antmaze.BatchedAnts` (N ants, one MjData each, healthy check, resets);
4. the same on ``--threads`` threads (MuJoCo releases the GIL; the states are the same);
5. raw ``mujoco.mj_step(model, data, 5)`` on the same model and N MjData, one core, nothing else.

Every way starts the N ants at s0 and steps them for T control steps (5 MuJoCo steps of 0.01 s each) with the
same random discrete torques (Appendix B.2's 5 values per dimension); each is timed ``--repeats``
times and the best is kept (the machine may be shared). The four simulate the same trajectories,
except that the batched stepper puts an ant that flips over back at s0 (the others let it lie).
A script, not a test: timings vary.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco
import numpy as np

from erl_lite.envs.antmaze import BatchedAnts, make_gym_env


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ants", type=int, default=32, help="N, ants stepped together")
    parser.add_argument("--steps", type=int, default=200, help="T, control steps per timing")
    parser.add_argument("--repeats", type=int, default=3, help="timings per way (best kept)")
    parser.add_argument("--threads", type=int, default=2, help="threads of the threaded batched stepper")
    args = parser.parse_args(argv)
    N, T = args.ants, args.steps
    rng = np.random.default_rng(0)

    ants = BatchedAnts(N)
    threaded = BatchedAnts(N, num_threads=args.threads)
    qpos0, qvel0 = ants.s0_state()
    ctrl = ctrl32 = None

    # 1. the gymnasium-robotics env in a loop: N envs, each stepped in turn
    envs = [make_gym_env() for _ in range(N)]
    for e in envs:
        e.reset(seed=0)

    def to_s0(env_list):
        for e in env_list:
            e.unwrapped.ant_env.set_state(qpos0, qvel0)

    def gym_loop():
        to_s0(envs)
        for t in range(T):
            for i, e in enumerate(envs):
                e.step(ctrl32[t, i])

    # 2. SyncVectorEnv of N envs
    import gymnasium as gym

    vec = gym.vector.SyncVectorEnv([make_gym_env for _ in range(N)])
    vec.reset(seed=0)

    def sync_vec():
        to_s0(vec.envs)
        for t in range(T):
            vec.step(ctrl32[t])

    # 3. the batched stepper
    def batched():
        ants.reset_to_s0(np.ones(N, dtype=bool))
        for t in range(T):
            ants.step(ctrl[t])

    def batched_threads():
        threaded.reset_to_s0(np.ones(N, dtype=bool))
        for t in range(T):
            threaded.step(ctrl[t])

    # 5. raw mj_step on the same model
    model = ants.model
    datas = [mujoco.MjData(model) for _ in range(N)]

    def raw():
        for d in datas:
            d.qpos[:], d.qvel[:] = qpos0, qvel0
        for t in range(T):
            for d, a in zip(datas, ctrl[t]):
                d.ctrl[:] = a
                mujoco.mj_step(model, d, 5)

    steps = N * T
    print(f"AntMaze_UMaze-v5, {N} ants x {T} control steps (5 MuJoCo steps each), best of {args.repeats}; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, mujoco {mujoco.__version__}")
    for label, lo, hi in (("all 5 values (-1 .. 1): ants flip over, the batched stepper resets them", 0, 5),
                          ("moderate (-0.5, 0, 0.5): fewer flips, so fewer resets in the batched stepper", 1, 4)):
        ctrl = ants.continuous(rng.integers(lo, hi, size=(T, N, ants.action_dim)))  # [T, N, 8]
        ctrl32 = ctrl.astype(np.float32)
        flips = ants.num_unhealthy
        rates = {}
        for name, fn in (("gymnasium-robotics env, loop", gym_loop), ("gymnasium SyncVectorEnv", sync_vec),
                         ("erl_lite BatchedAnts", batched),
                         (f"erl_lite BatchedAnts, {args.threads} threads", batched_threads), ("raw mj_step", raw)):
            rates[name] = steps / best_of(fn, args.repeats)
        print(f"random torques, {label}")
        for name, rate in rates.items():
            print(f"  {name:32s} {rate:9.0f} control steps/s")
        b = rates["erl_lite BatchedAnts"]
        print(f"  batched / raw mj_step:        {b / rates['raw mj_step']:.2f}x  (goal >= 0.9x)")
        print(f"  batched / gymnasium loop:     {b / rates['gymnasium-robotics env, loop']:.2f}x  (goal >= 1.3x)")
        print(f"  batched / SyncVectorEnv:      {b / rates['gymnasium SyncVectorEnv']:.2f}x")
        bt = rates[f"erl_lite BatchedAnts, {args.threads} threads"]
        print(f"  {args.threads} threads / 1 thread:         {bt / b:.2f}x  (goal >= 1.7x with 2 threads on 2 free cores)")
        print(f"  {args.threads} threads / raw mj_step:      {bt / rates['raw mj_step']:.2f}x")
        print(f"  batched: ants reset for flipping over, per timing: {(ants.num_unhealthy - flips) / args.repeats:.0f}")
    [e.close() for e in envs], vec.close(), threaded.close()


if __name__ == "__main__":
    main()
