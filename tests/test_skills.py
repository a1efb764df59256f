import numpy as np
import pytest
import torch

from erl_lite.agent import low_level_rewards

from erl_lite.envs.gridworld import GridWorld
from erl_lite.networks import directions
from erl_lite.skills import rollout, skill_updates, train_skills

# a corridor of 12 cells, s0 at the left end; phi = (position, 0): direction 0° is "right", 180° "left"
CORRIDOR = GridWorld.from_ascii("#" * 14 + "\n#S" + "." * 11 + "#\n" + "#" * 14)
PHI = np.stack([np.arange(CORRIDOR.n_states, dtype=float), np.zeros(CORRIDOR.n_states)], 1)


@pytest.fixture(scope="module")
def skills():
    return train_skills(CORRIDOR, PHI, skill_length=4, num_walkers=16, num_updates=120, seed=0)


def test_skills_follow_their_direction(skills):
    agent = skills["agent"]
    right = rollout(agent, CORRIDOR, 6, direction=0, num_rollouts=32, seed=1)
    left = rollout(agent, CORRIDOR, 6, direction=4, num_rollouts=32, seed=1)
    assert right.shape == (32, 5)  # one skill of c = 4 steps, start included
    assert (right[:, 0] == 6).all()
    assert right[:, -1].mean() > 8.5 and left[:, -1].mean() < 3.5  # a random walk stays near 6
    phi = torch.as_tensor(PHI, dtype=torch.float32)
    omega = torch.as_tensor(directions(8, 2))
    for k, traj in ((0, right), (4, left)):  # eq. (2): cos of a unit step along +-x
        traj = torch.as_tensor(traj)
        assert low_level_rewards(phi[traj[:, :-1]], phi[traj[:, 1:]], omega[k]).mean() > 0.6


def test_history_rows_and_shapes(skills):
    rows = skills["history"]
    assert [r["update"] for r in rows][-1] == 120 and len(rows) == 12
    assert set(rows[0]) == {"update", "r_low_by_dir", "r_low", "r_hi", "entropy_hi", "entropy_low", "reach"}
    assert len(rows[0]["r_low_by_dir"]) == 8
    # pi_low starts near uniform (entropy log 4) and learns to follow its direction: over the second half of
    # training its entropy stays well below the uniform policy's (a batch's estimate is noisy: seed 0's rows
    # go 0.55, 0.36, 0.56, 0.33, ..., 0.58, so the last row is not always below the first)
    entropy = np.array([r["entropy_low"] for r in rows])
    assert (entropy < np.log(4) + 1e-6).all() and entropy[len(entropy) // 2:].mean() < 0.5 * np.log(4)


def test_covering_policy_prefers_directions_that_travel():
    out = train_skills(CORRIDOR, PHI, skill_length=4, num_skills=2, num_walkers=16, num_updates=120,
                       train_hi=True, prior="nonuniform", p_reset=1.0, hi_reward_scale=3.0, seed=0)
    probs_hi, _ = out["agent"].policy_tables()
    rightwards = directions(8, 2)[:, 0] > 1e-6  # from s0 only moving right travels in phi
    assert probs_hi[CORRIDOR.start, rightwards].sum() > 0.8
    trajs = rollout(out["agent"], CORRIDOR, CORRIDOR.start, direction=None, num_rollouts=16, seed=2)
    assert trajs.shape == (16, 9) and trajs[:, -1].mean() > 5


def test_bad_phi_shape_is_an_error():
    with pytest.raises(ValueError, match="phi must be"):
        train_skills(CORRIDOR, PHI[:5], num_updates=1)


def test_skill_updates_per_budget():
    assert skill_updates("smoke") < skill_updates("book") <= skill_updates("paper")
