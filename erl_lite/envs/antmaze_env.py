"""AntMaze as a gymnasium environment: one ant, continuous torques (for SAC, Figure 7).

The twin of :class:`erl_lite.envs.pointmaze_env.PointMazeEnv` for the ant: one ant of
the batched stepper (:class:`~erl_lite.envs.antmaze.BatchedAnts`, whose steps are
gymnasium-robotics' ``AntMaze_UMaze-v5`` steps, ``tests/test_antmaze.py``), with the
task apart: no reward and no goal here; the goal reward and the end at the goal are
:class:`erl_lite.envs.rewards.PositionGoalReward`.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .antmaze import OBS_DIM, AntMazeTask, BatchedAnts, ant_task

# only falls and flips end an ant's walk, not hops above Ant-v5's 1 m: the range of the stored AntMaze
# representation's run (MujocoERLConfig.unhealthy = "fallen"), whose phi shapes the reward
FALLEN = ant_task("fallen")


class AntMazeEnv(gym.Env):
    """The ant in the AntMaze U (4 m cells), starting at s0, without reward.

    ## Description
    gymnasium-robotics' ``AntMaze_UMaze-v5`` ant (contact forces off, 5 MuJoCo steps of
    0.01 s per control step), stepped by :class:`~erl_lite.envs.antmaze.BatchedAnts` with
    one ant.

    ## Observation Space
    ``Box(-inf, inf, (29,), float32)``: the torso's position (x, y) divided by the map's
    half-width (10 m: what phi reads, :class:`erl_lite.domains.MujocoDomain`), in [-1, 1],
    then gymnasium-robotics' 27-dim ``observation`` (``qpos[2:]``, ``qvel``). The position
    is part of the state here because the goal task needs it; gymnasium-robotics gives it
    as ``achieved_goal``.

    ## Action Space
    ``Box(-1, 1, (8,), float32)``: the 8 hip and ankle torques, as ``Ant-v5``, times
    ``action_scale`` (0.5: half the range, as ERL's ants, ``MUJOCO_PRESETS["antmaze"]``).

    ## Starting State
    At rest at s0, the centre of cell (1, 1), (x, y) = (-4, 4) m, in the model's rest pose;
    no noise (the representations of Section 4.2 are learned from this s0).

    ## Reward
    0: the maze is rewardless; a goal task wraps it.

    ## Episode End
    Never terminates; a ``TimeLimit`` truncates. An ant that falls (torso below 0.2 m),
    flips or reaches a non-finite state (:meth:`~erl_lite.envs.antmaze.AntMazeTask.unhealthy`
    with ``healthy_z = (0.2, inf)``, the stored representation's setting) is put back at s0 and the episode goes
    on, as in representation learning (Algorithm 1's walkers): a fall costs the way back,
    never an end that would stop a negative dense reward. ``info["xy"]`` is the position
    after the step, ``info["fell"]`` whether the ant was put back at s0 in it.

    ## Arguments
    ``task``: the :class:`~erl_lite.envs.antmaze.AntMazeTask` (start, geometry, healthy range;
    default :data:`FALLEN`); ``action_scale``: the fraction of the torque range an action in
    [-1, 1] spans (uniformly random actions fall 7.9 times per 1000 steps at 1, 0.7 at 0.5).
    """

    metadata = {"render_modes": []}

    def __init__(self, task: AntMazeTask | None = None, action_scale: float = 1.0):
        if not 0.0 < action_scale <= 1.0:
            raise ValueError(f"action_scale must be in (0, 1], got {action_scale}")
        self.ants = BatchedAnts(1, FALLEN if task is None else task)
        self.action_scale = float(action_scale)
        self.task = self.ants.task
        self.scale = self.task.geometry.x_center  # half-width of the map (m)
        self.observation_space = spaces.Box(-np.inf, np.inf, (2 + OBS_DIM,), np.float32)
        low, high = self.ants.ctrl_low.astype(np.float32), self.ants.ctrl_high.astype(np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self._reset_mask = np.ones(1, dtype=bool)

    @property
    def xy(self) -> np.ndarray:
        """[2] the torso's position (m)."""
        return self.ants.xy[0]

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.ants.xy[0] / self.scale, self.ants.observation()[0]]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.ants.reset_to_s0(self._reset_mask)
        return self._obs(), {"xy": self.xy, "fell": False}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(1, -1), self.ants.ctrl_low, self.ants.ctrl_high)
        ctrl = self.action_scale * a
        fell = bool(self.ants.step(ctrl)[0])
        return self._obs(), 0.0, False, False, {"xy": self.xy, "fell": fell}

    def close(self):
        self.ants.close()
