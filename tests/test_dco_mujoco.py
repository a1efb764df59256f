"""DCO in the PointMaze and Figure 8's MuJoCo high level, against values computed by hand."""
import json

import numpy as np
import pytest
import torch

import erl_lite as erl
from erl_lite import dco_mujoco as D
from erl_lite.evaluate import hierarchy_mujoco as HM
from erl_lite.metrics import laplacian_eigenvectors


def identity_phi() -> torch.nn.Module:
    """phi(x) = x on scaled positions."""
    lin = torch.nn.Linear(2, 2)
    with torch.no_grad():
        lin.weight.copy_(torch.eye(2))
        lin.bias.zero_()
    return lin


def test_second_eigenvector_recovers_the_exact_one_from_any_rotated_span():
    env = erl.GridWorld.load("tmaze")
    _, vec = laplacian_eigenvectors(env, 1)
    e1 = vec[:, 0]
    const = np.full(env.n_states, 1 / np.sqrt(env.n_states))
    angle = 0.7
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    values = np.stack([3.0 * const, e1], 1) @ R + np.array([0.5, -2.0])  # any rotation, any offset
    mean, direction, scale = D.second_eigenvector(values)
    f = (values - mean) @ direction / scale
    np.testing.assert_allclose(f.std(), 1.0, rtol=1e-10)
    np.testing.assert_allclose(abs(np.corrcoef(f, e1)[0, 1]), 1.0, atol=1e-10)


def test_intrinsic_reward_and_termination_by_hand():
    # f(s) = -x (phi the identity, direction (1, 0), sign -1): the option goes to larger x
    opt = D.CoveringOption(identity_phi(), mean=[0.0, 0.0], direction=[1.0, 0.0], scale=1.0, sign=-1.0,
                           threshold=-0.25)
    s = np.array([[0.1, 0.0], [0.2, 0.5], [-0.4, 0.3]])
    s_next = np.array([[0.3, 0.0], [0.1, 0.5], [-0.4, 0.9]])
    np.testing.assert_allclose(opt.f(s), [-0.1, -0.2, 0.4], atol=1e-7)
    np.testing.assert_allclose(opt.reward(s, s_next), [0.2, -0.1, 0.0], atol=1e-7)
    np.testing.assert_array_equal(opt.terminates(np.array([[0.3, 0.0], [0.25, 1.0], [0.2, 0.0]])),
                                  [True, True, False])
    # scale and mean enter as written: f = sign * ((phi - mean) . direction) / scale
    opt2 = D.CoveringOption(identity_phi(), mean=[1.0, 0.0], direction=[0.0, 1.0], scale=2.0, sign=1.0)
    np.testing.assert_allclose(opt2.f(np.array([[5.0, 3.0]])), [1.5])


def test_stacked_options_match_each_option():
    gen = torch.Generator().manual_seed(0)
    rng = np.random.default_rng(0)
    options = []
    for k in range(8):
        phi = erl.networks.DenseMLP(2, 2, 16, gen)
        actor = D.make_actor(8)
        options.append(D.CoveringOption(phi, rng.normal(size=2), rng.normal(size=2), 0.5 + k, (-1) ** k,
                                        threshold=rng.normal(), actor=actor))
    bank = HM.DCOOptions(options)
    xy = rng.uniform(-1, 1, (30, 2)).astype(np.float32)
    obs = np.concatenate([xy, rng.uniform(-1, 1, (30, 2))], 1).astype(np.float32)
    np.testing.assert_allclose(bank.f(xy), np.stack([o.f(xy) for o in options], 1), atol=1e-5)
    np.testing.assert_array_equal(bank.terminates(xy), np.stack([o.terminates(xy) for o in options], 1))
    k = rng.integers(0, 8, 30)
    want = np.stack([options[j].act(obs[i:i + 1])[0] for i, j in enumerate(k)])
    np.testing.assert_allclose(bank.act(None, obs, k, None, None), want, atol=1e-6)


def test_option_state_dict_round_trip():
    cfg = D.DCOConfig(hidden=8, ddpg_hidden=8)
    opt = D.CoveringOption(erl.networks.DenseMLP(2, 2, 8), [0.1, 0.2], [0.6, 0.8], 2.0, -1.0, 0.3,
                           D.make_actor(8))
    back = D.CoveringOption.from_state_dict(opt.state_dict(), cfg)
    xy = np.random.default_rng(1).uniform(-1, 1, (5, 2))
    np.testing.assert_allclose(back.f(xy), opt.f(xy))
    obs = np.random.default_rng(2).uniform(-1, 1, (5, 4))
    np.testing.assert_allclose(back.act(obs), opt.act(obs))


class CountingSet:
    """A fake low-level set: zero force, counts its calls; ``blocked`` options terminate everywhere."""

    def __init__(self, blocked=()):
        self.blocked, self.act_calls, self.steps = set(blocked), 0, 0

    def act(self, xy, obs, k, values, rng):
        self.act_calls += 1
        self.steps += len(k)
        return np.zeros((len(k), 2))

    def terminates(self, xy_scaled):
        out = np.zeros((len(xy_scaled), 8), bool)
        out[:, sorted(self.blocked)] = True
        return out


def test_high_level_calls_frozen_policies_for_exactly_5_calls_of_200_steps():
    cfg = HM.MujocoHierarchyConfig(num_batches=2, seeds=(0,))
    ours, dco = CountingSet(), CountingSet(blocked=range(7))
    res = HM.train_hierarchy(cfg, {("ours", 0): ours, ("dco", 0): dco})
    # 2 batches x 1000 control steps, each set called once a step for its agents' 2 x 8 walkers
    assert ours.act_calls == dco.act_calls == 2 * 5 * 200
    assert ours.steps == dco.steps == 2 * 5 * 200 * 2 * 8
    # 5 decisions an episode, 8 episodes a batch; options 0-6 of "dco" are never available
    np.testing.assert_array_equal(res["calls"].sum(-1), np.full((4, 2), 40))
    for v in ("dco", "dco-random"):
        np.testing.assert_array_equal(res["calls"][HM.agent_rows(res, v), :, 7], [[40, 40]])
    # at rest at s0 under zero force: no success, the whole corridor (6 m) still to go
    np.testing.assert_array_equal(res["success"], 0.0)
    np.testing.assert_allclose(res["goal_distance"], 6.0)
    np.testing.assert_allclose(res["closest"], 6.0)


def test_mujoco_verdicts_by_hand():
    cfg = HM.MujocoHierarchyConfig(num_batches=2, seeds=(0,))
    res = dict(config=cfg, agents=[(v, 0) for v in cfg.variants],
               success=np.array([[0.0, 0.75], [0.0, 0.25], [0.0, 0.0], [0.0, 0.0]]),
               closest=np.array([[5.0, 1.0], [6.0, 3.0], [6.0, 6.0], [6.0, 5.0]]))
    (row,) = HM.verdicts({"pointmaze": res}, fraction=0.5)
    assert row["ours_success"] == 0.75 and row["dco_success"] == 0.25
    assert row["ours_reaches"] and row["dco_fails"] and row["dco_random_closest"] == 5.0


def test_a_tiny_option_trains_and_descends_f():
    cfg = D.DCOConfig(num_batches=1, num_walkers=8, horizon=50, laprep_updates=30, ddpg_gradient_steps=30,
                      hidden=16, ddpg_hidden=16)
    out = D.train_option(cfg)
    opt, m = out["option"], out["metrics"]
    assert m["num_samples"] == 400
    # the threshold is the 5% quantile of f over the data: about 5% of the data lies in T
    assert -5 < opt.threshold < 0
    traj = D.rollout_options([opt], np.array([[0.0, 1.0]]), 10)
    assert traj.shape == (1, 1, 11, 2) and np.isfinite(traj).all()


@pytest.mark.parametrize("env", ["pointmaze"])
def test_cli_smoke_writes_provenance_and_resumes(tmp_path, env):
    from erl_lite.__main__ import main

    out = tmp_path / "fig8"
    assert main(["hierarchy", "--env", env, "--budget", "smoke", "--out", str(out)]) == 0
    prov = json.loads((out / "provenance.json").read_text())
    seg = prov["segments"][-1]
    assert seg["status"] == "finished" and seg["command"].startswith("python -m erl_lite hierarchy")
    assert {"git_commit", "machine", "wall_s"} <= set(seg)
    # which stored ERL run each high-level seed calls the skills of, and at which update
    for seed, source in seg["skills"].items():
        name = HM.STORED_ERL[env].format(seed=int(seed))
        run = erl.experiments.stored_run(name)
        assert source == f"results/{name} at update {None if run is None else run['history'][-1]['update']}"
    curves = json.loads((out / "curves-s0.json").read_text())
    assert np.array(curves["success"]).shape == (4, 2)
    stamp = (out / "curves-s0.json").stat().st_mtime_ns
    assert main(["hierarchy", "--env", env, "--budget", "smoke", "--out", str(out)]) == 0
    assert (out / "curves-s0.json").stat().st_mtime_ns == stamp  # read back, not trained again
    assert len(json.loads((out / "provenance.json").read_text())["segments"]) == 2


def test_mujoco_figure_data_and_drawing_from_a_tiny_run():
    from erl_lite.figures import fig8
    from erl_lite.runs import to_plain

    cfg = HM.MujocoHierarchyConfig(num_batches=3, seeds=(0, 1), call_length=5)
    sets = {(v, k): CountingSet() for v in ("ours", "dco") for k in cfg.seeds}
    res = HM.train_hierarchy(cfg, sets)
    res.update(config=cfg, L=cfg.num_calls, c=cfg.call_length, measures={"ours": {"0": {"travelled_m": 0.0}}})
    data = fig8.mujoco_figure_data({"pointmaze": res})
    entry = data["pointmaze"]["variants"]["dco"]
    assert np.array(entry["closest"]).shape == (2, 3)
    from erl_lite.evaluate.hierarchy import ema

    np.testing.assert_allclose(entry["success_smoothed_mean"], ema(
        res["success"][HM.agent_rows(res, "dco")]).mean(0))
    json.dumps(to_plain(data))
    fig = fig8.draw_figure({}, "smoke", {"pointmaze": res})
    assert len(fig.axes) == 2


def test_distance_to_goal_by_hand():
    from erl_lite.envs.pointmaze import PointMazeTask

    task = PointMazeTask()  # s0 (-1, 1), g (-1, -1), corridor 6 m through (1, 1) and (1, -1)
    xy = np.array([[-1.0, 1.0], [1.0, 0.0], [-1.0, -1.0], [-1.3, -1.3]])
    # s0: the whole corridor; (1, 0): 3 m along it; g: 0; the dead end beyond g: 0 m along the
    # centre line, which ends at g, but 0.3 * sqrt(2) m from g
    np.testing.assert_allclose(HM.distance_to_goal(task, xy), [6.0, 3.0, 0.0, 0.3 * np.sqrt(2)], atol=1e-12)
