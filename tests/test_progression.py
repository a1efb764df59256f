import json

import numpy as np
import pytest

from erl_lite import figures, progression
from erl_lite.envs.gridworld import GridWorld
from erl_lite.experiments import spec

CORRIDOR = GridWorld.from_ascii("#######\n#S....#\n#######")  # states 0..4, s0 = 0, furthest 4


def fake_result():
    snaps = np.stack([np.stack([np.arange(5.0) * k, np.zeros(5)], 1) for k in (1, 2)]).astype(np.float32)
    history = [dict(update=u, reach=r, dynamics_rank=0.5, entropy_low=1.0, loss_boredom=3.0)
               for u, r in ((1, 1), (2, 3), (3, 2), (4, 2))]
    return dict(snapshots=snaps, snapshot_updates=np.array([2, 4]), history=history,
                embedding=snaps[-1], metrics=dict(dynamics_rank=1.0, coverage=0.8))


def test_reach_so_far_is_the_running_maximum_by_hand():
    x, frac = progression.reach_so_far(fake_result(), CORRIDOR)
    assert x.tolist() == [1, 2, 3, 4] and frac.tolist() == [0.25, 0.75, 0.75, 0.75]


def test_snapshot_table_by_hand():
    table = progression.snapshot_table(fake_result(), CORRIDOR)
    assert table["updates"] == [2, 4] and table["reach"] == [3, 3] and table["furthest"] == 4
    assert table["dynamics_rank"] == pytest.approx([1.0, 1.0])
    assert np.array(table["embeddings"]).shape == (2, 5, 2)
    json.dumps(table)  # plain JSON


def test_spread_and_final_numbers():
    e = np.array([[1.0, 0.0], [-1.0, 0.0]])
    assert progression.spread(e) == pytest.approx(1.0)
    out = progression.final_numbers(fake_result(), CORRIDOR)
    assert out["reach_fraction"] == 0.75 and out["coverage"] == 0.8
    assert out["spread"] == pytest.approx(np.sqrt(8.0))  # positions 0, 2, 4, 6, 8: rms distance to 4


def test_switching_utility_by_hand():
    res = fake_result()
    out = progression.switching_utility(res, CORRIDOR, skill_length=3)
    assert out["updates"].tolist() == [2, 4] and out["boredom_per_step"].tolist() == [1.0, 1.0]
    # snapshot 1: phi(s) = s; explored states: distance <= 3. Mean over the 4 moves of ||phi(s')-phi(s)||^2
    step = np.array([(1 + 0 + 0 + 0) / 4] + [(1 + 1) / 4] * 3)  # left end bumps left/up/down
    assert out["rw_step"][0] == pytest.approx(step.mean())
    assert out["rw_step"][1] == pytest.approx(4 * step.mean())  # phi scaled by 2


def summary(ab_reach, de_reach, ab_rank, de_rank):
    row = lambda reach, rank: {0: dict(reach_fraction=reach, dynamics_rank=rank, coverage=0.5)}  # noqa: E731
    return {"umaze": {"ablation": row(ab_reach, ab_rank), "default": row(de_reach, de_rank)}}


@pytest.mark.parametrize("ab, de, words", [
    (0.5, 1.0, "exploration stopped short"),
    (1.0, 0.95, "we do not see the paper's effect"),
    (0.9, 0.6, "against the paper"),
])
def test_exploration_wording_follows_the_numbers(ab, de, words):
    text = progression.describe_exploration(summary(ab, de, 0, 0), "umaze")
    assert words in text and f"{ab:.0%}" in text


@pytest.mark.parametrize("ab, de, words", [
    (0.5, 0.9, "less dynamics-aware"), (0.95, 0.6, "against the paper"), (0.9, 0.92, "the same within"),
])
def test_rank_wording_follows_the_numbers(ab, de, words):
    assert words in progression.describe_rank(summary(1, 1, ab, de), "umaze")


def test_specs_are_the_shared_runs():
    specs = progression.progression_specs("smoke")
    assert specs[0] == spec("erl", "umaze", seed=0, budget="smoke") and len(specs) == 9
    ab = progression.ablation_specs("smoke")
    assert len(ab) == 2 * sum(len(s) for s in progression.ABLATION_SEEDS.values())
    assert all(s["boredom_weight"] == 0.0 for s in ab)


def test_figures_are_registered():
    names = figures.available()
    assert {"fig3", "fig9", "fig10"} <= set(names)


def test_fig3_and_fig9_at_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path / "runs"))
    monkeypatch.setenv("ERL_PROCESSES", "1")
    fig, data = figures.make("fig3", "smoke", out=tmp_path)
    assert (tmp_path / "fig3.png").stat().st_size > 10000
    assert set(data) == set(progression.MAZES) and set(data["umaze"]) == {0, 1, 2}
    row = data["tmaze"][1]
    assert len(row["updates"]) == len(row["dynamics_rank"]) == len(row["reach"]) == len(row["embeddings"])
    payload = json.loads((tmp_path / "fig3.json").read_text())
    assert payload["budget"] == "smoke" and "umaze" in payload["data"]
    fig, data = figures.make("fig9", "smoke")
    assert data["prior"] == "nonuniform" and set(data["summary"]["tmaze"]["ablation"]) == {0}
    assert set(data["summary"]["umaze"]["default"]) == {0, 1, 2}
    html = progression.progression_animation("smoke")
    assert "<input" in html and 'type="range"' in html and html.count("data:image/png") >= 2
