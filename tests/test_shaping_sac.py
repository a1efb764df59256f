"""Reward shaping in the PointMaze with SB3's SAC (evaluate/shaping_sac.py): phi, the episode log, the
reward-scale search, caching and the CLI's stored runs with provenance."""
import json

import numpy as np
import pytest
import torch

from erl_lite.__main__ import main
from erl_lite.config import replace
from erl_lite.evaluate import shaping, shaping_sac as S
from erl_lite.networks import DenseMLP
from erl_lite.runs import RunStore

TINY = dict(total_steps=120, learning_starts=50, hidden=16, batch_size=32, episode_length=40)


def test_numpy_phi_equals_the_torch_network():
    net = DenseMLP(2, 3, 32, torch.Generator().manual_seed(0))
    phi = S.MLPPhi(net.state_dict(), scale=2.5)
    xy = np.random.default_rng(0).uniform(-1.5, 1.5, size=(50, 2))
    with torch.no_grad():
        ref = net(torch.as_tensor(xy / 2.5, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(phi(xy), ref, rtol=1e-5, atol=1e-6)
    assert phi(xy[0]).shape == (3,)


def test_stored_erl_phi_is_the_runs_embedding():
    from erl_lite.experiments import stored_run

    run = stored_run("pointmaze/erl-nonuniform-s0")
    if run is None:
        pytest.skip("no stored PointMaze run (not a checkout)")
    np.testing.assert_allclose(S.phi_from_result(run)(run["grid_xy"]), run["embedding"], rtol=1e-4, atol=1e-4)


def test_search_score_and_best_scale_by_hand():
    # success at steps 100, 200 (0 then 1); progress 2 then 6: interpolated on [0, 200] at 0, 100, 200
    run = {"episodes": {"steps": [100, 200], "success": [0.0, 1.0], "progress": [2.0, 6.0]}}
    assert S.search_score(run, 200, num_points=3) == pytest.approx(((0 + 0 + 1) / 3, (2 + 2 + 6) / 3))
    assert S.search_score({"episodes": {"steps": [], "success": [], "progress": []}}, 200) == (0.0, 0.0)
    exp = S.shaping_preset("smoke", "pointmaze", variants=("l2", "sparse"), search_scales=(1.0, 0.01))
    never = {"episodes": {"steps": [100, 200], "success": [0.0, 0.0], "progress": [1.0, 1.0]}}
    further = {"episodes": {"steps": [100, 200], "success": [0.0, 0.0], "progress": [3.0, 3.0]}}
    search = {("l2", 1.0): never, ("l2", 0.01): run, ("sparse", 1.0): never, ("sparse", 0.01): further}
    assert S.best_scales(exp, search) == {"l2": 0.01, "sparse": 0.01}  # success first, then progress
    search[("sparse", 0.01)] = never
    assert S.best_scales(exp, search)["sparse"] == 1.0  # equal: the first


def test_curves_pad_with_nan_in_variant_then_seed_order():
    exp = S.shaping_preset("smoke", "pointmaze", variants=("l2", "sparse"))
    ep = lambda n: {k: list(range(1, n + 1)) for k in S.EPISODE_KEYS}  # noqa: E731
    runs = {("l2", 0): {"episodes": ep(2)}, ("l2", 1): {"episodes": ep(3)},
            ("sparse", 0): {"episodes": ep(1)}, ("sparse", 1): {"episodes": ep(2)}}
    out = S.curves(exp, runs)
    assert out["seeds"].tolist() == [0, 1, 0, 1] and out["variants"] == ["l2", "sparse"]
    np.testing.assert_array_equal(out["steps"], [[1, 2, np.nan], [1, 2, 3], [1, np.nan, np.nan], [1, 2, np.nan]])
    assert shaping.agent_rows(out, "sparse").tolist() == [2, 3]


def test_a_tiny_sac_run_logs_every_episode():
    cfg = S.SACConfig(variant="sparse", **TINY)
    out = S.train_agent(cfg)
    e = out["episodes"]
    # 120 steps of 40-step episodes, no success (the goal is 6 m away): three truncated episodes
    assert e["steps"] == [40, 80, 120] and e["length"] == [40, 40, 40]
    assert e["success"] == [0.0] * 3 and e["return"] == [0.0] * 3 and e["goal_return"] == [0.0] * 3
    assert all(0.0 <= p < 6.0 for p in e["progress"])
    l2 = S.train_agent(S.SACConfig(variant="l2", reward_scale=0.5, **TINY), S.PositionPhi())["episodes"]
    # every step's L2 reward is in [-0.5 * 2.9, 0) (no point of the U is 2.9 m from g)
    assert all(-0.5 * 2.9 * 40 < r < 0 for r in l2["return"])


def tiny_experiment(variants=("l2", "sparse")):
    return dict(variants=variants, seeds=(0, 1), search_scales=(1.0, 0.01), agent=TINY)


def test_experiment_searches_then_trains_the_other_seeds_and_caches(tmp_path, monkeypatch):
    store = RunStore(tmp_path / "runs")
    monkeypatch.setattr(S, "stored_dir", lambda maze="pointmaze": None)
    res = S.get_sac_shaping("smoke", processes=1, progress=False, store=store, **tiny_experiment())
    assert set(res["search"]) == {(v, s) for v in ("l2", "sparse") for s in (1.0, 0.01)}
    assert set(res["scales"]) == {"l2", "sparse"} and set(res["scales"].values()) <= {1.0, 0.01}
    for v in ("l2", "sparse"):
        assert res["runs"][v, 0] is res["search_runs"][v, res["scales"][v]]  # seed 0 is the search's run
        assert res["runs"][v, 1]["config"]["reward_scale"] == res["scales"][v]
    assert res["steps"].shape[0] == 4 and np.nanmax(res["steps"]) == 120
    assert len(list(store.root.glob("sac-shaping-*"))) == 6  # 2 variants x (2 search runs + 1 other seed)
    # the chapter's table: each seed's last 10% of episodes (here the last one of three), by hand
    summary = S.final_summary(res)
    for v in ("l2", "sparse"):
        for i, seed in enumerate((0, 1)):
            e = res["runs"][v, seed]["episodes"]
            assert summary[v]["success"][i] == e["success"][-1] and summary[v]["progress"][i] == e["progress"][-1]
            assert summary[v]["whole"][i] == np.mean(e["success"]) and summary[v]["episodes"][i] == 3
            assert summary[v]["falls"][i] == e["falls"][-1] == 0  # the point never falls

    def no_training(*args, **kwargs):
        raise AssertionError("a stored run was trained again")

    monkeypatch.setattr(S, "train_agent", no_training)
    again = S.get_sac_shaping("smoke", processes=1, progress=False, store=store, **tiny_experiment())
    np.testing.assert_array_equal(again["success"], res["success"])


def test_cli_stores_the_runs_with_provenance(tmp_path, monkeypatch):
    preset = S.shaping_preset
    monkeypatch.setattr(S, "shaping_preset",
                        lambda budget=None, maze="pointmaze", **kw: preset(budget, maze, **tiny_experiment(("l2",))))
    monkeypatch.setattr(S, "stored_dir", lambda maze="pointmaze": None)
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path / "runs"))
    out = tmp_path / "shaping"
    assert main(["shaping", "--budget", "smoke", "--out", str(out), "--processes", "1"]) == 0
    files = sorted(p.name for p in (out / "sac").iterdir())
    assert len(files) == 3 and "l2-rs1-s0.json" in files and "l2-rs0.01-s0.json" in files
    run = json.loads((out / "sac" / "l2-rs1-s0.json").read_text())
    assert run["config"]["variant"] == "l2" and run["wall_s"] > 0 and len(run["episodes"]["steps"]) == 3
    prov = json.loads((out / "provenance.json").read_text())
    seg = prov["segments"][0]
    assert seg["command"] == f"python -m erl_lite shaping --budget smoke --out {out} --processes 1"
    assert seg["status"] == "finished" and seg["wall_s"] > 0 and seg["machine"]["cores"] >= 1
    assert "git_commit" in seg and sorted(seg["trained"]) == sorted(f"sac/{f}" for f in files)
    # run again: everything is there, nothing is trained, a second segment says so
    monkeypatch.setattr(S, "train_agent", lambda *a, **k: (_ for _ in ()).throw(AssertionError("retrained")))
    assert main(["shaping", "--budget", "smoke", "--out", str(out), "--processes", "1"]) == 0
    prov = json.loads((out / "provenance.json").read_text())
    assert len(prov["segments"]) == 2 and prov["segments"][1]["trained"] == []


def test_bad_configs_are_errors():
    with pytest.raises(ValueError, match="unknown variant"):
        S.SACConfig(variant="l3")
    with pytest.raises(ValueError, match="reward_scale"):
        S.SACConfig(reward_scale=0.0)
    with pytest.raises(ValueError, match="search_seed"):
        S.ShapingSACConfig(seeds=(1, 2), search_seed=0)


def test_grid_ascent_stops_at_the_wall_on_l2_and_reaches_g_on_the_oracle():
    from erl_lite.envs.pointmaze import PointMazeTask

    task = PointMazeTask()
    xy = task.geometry.grid(0.125, margin=0.0)  # every point of the free cells, 0.0625 m from the walls at least
    start = int(np.linalg.norm(xy - task.s0_xy, axis=1).argmin())
    l2 = -np.linalg.norm(xy - task.goal_xy, axis=1)
    path = S.grid_ascent(xy, l2, start, 0.125)
    # straight down from s0 to the last row above the wall (0.0625 m above its face at y = 0.5), then stuck
    np.testing.assert_allclose(xy[path[-1]], [xy[start][0], 0.5625])
    assert (np.diff(xy[path][:, 1]) < 0).all() and np.all(np.diff(l2[path]) > 0)
    oracle = -S.GeodesicPhi(task)(xy)[:, 0]
    end = xy[S.grid_ascent(xy, oracle, start, 0.125)[-1]]
    assert np.linalg.norm(end - task.goal_xy) < 0.1  # the oracle's ascent goes round the U to g


def test_geodesic_distance_is_a_shortest_path_on_the_grid():
    from erl_lite.envs.pointmaze import PointMazeTask

    task = PointMazeTask()
    xy = task.geometry.grid(0.125, margin=0.0)
    d = S.GeodesicPhi(task)(xy)[:, 0]
    # it grows by at most one step (0.125 m) between grid neighbours: a distance, continuous round the U
    cell = np.floor(xy / 0.125 + 1e-6).astype(int)
    key = {tuple(c): i for i, c in enumerate(cell)}
    for i, c in enumerate(cell):
        for dc in ((1, 0), (0, 1)):
            j = key.get(tuple(c + dc))
            if j is not None:
                assert abs(d[i] - d[j]) <= 0.125 + 1e-9
    assert d.max() == pytest.approx(np.sqrt(2.5) + 1 + np.linalg.norm(xy[d.argmax()] - [0.5, 0.5]))
    assert 4.5 < d.max() < 5.5 and xy[d.argmax()][0] < -1.4  # the top-left corner, round both inner corners


def test_a_random_policy_cannot_arrive_faster_than_the_speed_limit():
    # the shortest path round the wall is 2 sqrt(2.5) + 1 = 4.16 m (GeodesicPhi), less the 0.25 m radius;
    # at 5 m/s (and one step's force past it: 7.5 m/s at most, test_pointmaze.py) x 0.01 s: >= 52 steps
    reached = S.random_policy_success(20, 50, np.random.default_rng(0))
    assert reached.shape == (50,) and reached.max() == 0.0


def test_book_representations_come_from_the_stored_runs(tmp_path):
    store = RunStore(tmp_path / "runs")  # empty: anything not stored would be trained here
    if S.stored_dir() is None or not (S.stored_dir() / "laprep-uniform-s0" / "metrics.json").is_file():
        pytest.skip("no stored PointMaze shaping runs (not a checkout)")
    _, where = S.get_erl(0, "book", store)
    assert where == "results/pointmaze/erl-nonuniform-s0"
    run, where = S.get_laprep("uniform", 0, "book", store)
    assert where == "results/pointmaze/shaping/laprep-uniform-s0" and run["config"]["config"]["prior"] == "uniform"
    assert not store.root.exists()  # nothing trained
    from erl_lite.config import same_run
    from erl_lite.laprep_mujoco import laprep_mujoco_preset

    cfg = laprep_mujoco_preset("book", prior="uniform")
    stored = run["config"]["config"]
    assert same_run(stored, cfg) and not same_run(dict(stored, seed=1), cfg)



@pytest.mark.parametrize("maze", S.MAZES)
def test_the_book_budget_panel_is_read_whole_from_the_stored_runs(tmp_path, monkeypatch, maze):
    # a book build must not train any SAC agent or representation: every run of the book budget is stored
    if S.stored_dir(maze) is None or not (S.stored_dir(maze) / "provenance.json").is_file():
        pytest.skip(f"no stored {maze} shaping runs (not a checkout)")

    def boom(*args, **kwargs):
        raise AssertionError("trained a run the book budget should read from results/")

    monkeypatch.setattr(S, "train_agent", boom)
    monkeypatch.setattr("erl_lite.laprep_mujoco.train", boom)
    store = RunStore(tmp_path / "runs")
    pm = S.get_sac_shaping("book", maze, processes=1, progress=False, store=store)
    exp = pm["config"]
    assert exp.maze == maze and all(r["config"]["maze"] == maze for r in pm["runs"].values()
                                    if "maze" in r["config"])
    assert len(pm["runs"]) == len(exp.variants) * len(exp.seeds)
    assert len(pm["search_runs"]) == len(exp.variants) * len(exp.search_scales)
    assert not store.root.exists()


def test_the_antmaze_phi_is_the_long_runs_at_its_pinned_update(tmp_path):
    # every AntMaze agent shapes with one phi, copied from the long run at ANT_PHI's update
    path = None if S.stored_dir("antmaze") is None else S.stored_dir("antmaze") / S.ANT_PHI["file"]
    if path is None or not path.is_file():
        pytest.skip("no stored AntMaze phi (not a checkout)")
    result, where = S.get_erl(0, "book", maze="antmaze")
    assert where == f"results/antmaze/shaping/{S.ANT_PHI['file']}"
    phi = S.phi_from_result(result, "antmaze")
    assert phi.scale == 10.0 and phi(np.zeros((3, 2))).shape == (3, 2)
    with pytest.raises(FileNotFoundError, match="only seed 0"):
        S.get_erl(1, "book", maze="antmaze")
    # pin_ant_phi refuses a run at another update
    run = tmp_path / "run"
    run.mkdir()
    (run / "history.json").write_text('[{"update": 10}]')
    with pytest.raises(ValueError, match="not ANT_PHI's"):
        S.pin_ant_phi(run)


def test_reward_promise_in_the_antmaze_from_the_corridor_distance_and_from_the_position():
    from erl_lite.envs.antmaze import AntMazeTask

    task = AntMazeTask()
    xy = task.geometry.grid(0.5, margin=0.5)  # the Figure 6 grid of the stored AntMaze runs
    corridor = task.corridor
    left = corridor.length - corridor.progress(xy)  # distance to g along the corridor (m)
    exact = S.reward_promise(xy, left[:, None], task.s0_xy, task.goal_xy, left, 0.5)
    # phi = the distance itself: -|d(s) - d(g)| orders the grid as the walls do, and the ascent reaches g
    assert exact["rho"] == pytest.approx(1.0) and exact["stop_m"] < 0.5
    np.testing.assert_allclose(exact["reward"], -np.abs(left - left[exact["path"][-1]]), atol=1e-12)
    l2 = S.reward_promise(xy, xy, task.s0_xy, task.goal_xy, left, 0.5)
    # phi = the position (L2): the ascent goes straight down from s0 and stops above the wall, the whole
    # corridor still ahead
    start, stop = xy[l2["path"][0]], xy[l2["path"][-1]]
    assert stop[0] == start[0] and stop[1] < start[1] and l2["stop_m"] > 0.9 * corridor.length
    assert l2["rho"] < 0.9


def test_a_stopped_run_resumes_from_its_checkpoint_and_matches_the_uninterrupted_run_up_to_it(tmp_path):
    cfg = S.SACConfig(variant="l2", reward_scale=0.5, **dict(TINY, total_steps=200))
    whole = S.train_agent(cfg, S.PositionPhi())
    folder = tmp_path / "ckpt"
    first = S.train_agent(cfg, S.PositionPhi(), checkpoint=folder, checkpoint_every=40, stop_after=120)
    assert first["stopped_at"] == 120 and all((folder / f).is_file() for f in S.CHECKPOINT_FILES)
    assert first["episodes"]["steps"] == [40, 80, 120]
    with pytest.raises(ValueError, match="another run"):
        S.train_agent(replace(cfg, seed=1), S.PositionPhi(), checkpoint=folder)
    rest = S.train_agent(cfg, S.PositionPhi(), checkpoint=folder, progress=True)
    assert rest["resumed"] == [120] and "stopped_at" not in rest and not folder.exists()
    assert rest["episodes"]["steps"] == [40, 80, 120, 160, 200]
    for key in ("return", "progress", "end_x"):  # up to the checkpoint: the uninterrupted run, bit for bit
        assert rest["episodes"][key][:3] == whole["episodes"][key][:3], key
    with pytest.raises(ValueError, match="checkpoint folder"):
        S.train_agent(cfg, S.PositionPhi(), stop_after=40)
