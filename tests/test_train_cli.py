"""The `python -m erl_lite train` contract: its files, and its errors."""
import json

import numpy as np
import pytest

from erl_lite import GridWorld
from erl_lite.__main__ import main
from erl_lite.runs import RESULT_FILES, load_result, source_fingerprint


@pytest.mark.parametrize("method", ["erl", "laprep"])
def test_smoke_run_writes_every_file(method, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--method", method, "--env", "tmaze", "--budget", "smoke",
                 "--seed", "1", "--set", "dim=3", "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*RESULT_FILES, "provenance.json"])
    segments = json.loads((out / "provenance.json").read_text())["segments"]
    assert [(s["updates_from"], s["updates_to"], s["status"]) for s in segments] == [(0, 4, "finished")]
    env = GridWorld.from_name("tmaze")
    result = load_result(out)
    emb = np.load(out / "embedding.npy")
    assert emb.dtype == np.float32 and emb.shape == (env.n_states, 3)
    assert result["snapshots"].shape[1:] == (env.n_states, 3)
    assert len(result["snapshot_updates"]) == len(result["snapshots"])
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["config"]["seed"] == 1 and cfg["config"]["dim"] == 3 and cfg["method"] == method
    assert any(d["field"] == "dim" for d in cfg["deviations"])
    assert result["history"] and "wall_s" in result["metrics"]
    for row in result["history"]:
        assert {"update", "env_steps", "dynamics_rank", "wall_s"} <= set(row)


def test_boredom_weight_zero_is_the_ablation(tmp_path):
    out = tmp_path / "ablation"
    assert main(["train", "--env", "umaze", "--budget", "smoke", "--set", "boredom_weight=0",
                 "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "config.json").read_text())["config"]["boredom_weight"] == 0.0


def test_layout_file(tmp_path):
    layout = tmp_path / "corridor.txt"
    layout.write_text("#" * 32 + "\n#S" + "." * 29 + "#\n" + "#" * 32 + "\n")
    out = tmp_path / "run"
    assert main(["train", "--layout", str(layout), "--budget", "smoke", "--out", str(out), "--quiet"]) == 0
    assert np.load(out / "embedding.npy").shape == (30, 2)


@pytest.mark.parametrize("extra, message", [
    (["--env", "umaze", "--set", "colour=red"], "unknown config key 'colour'"),
    (["--env", "umaze", "--set", "p_reset=-1"], "p_reset is a probability"),
    (["--env", "umaze", "--set", "dim=two"], "bad value for dim"),
    (["--env", "umaze", "--set", "skill_length=500"], "skill_length (c=500) must be <= horizon (K=180)"),
    (["--layout", "/no/such/maze.txt"], "layout file not found"),
    (["--env", "lab"], "unknown maze 'lab'"),
    ([], "give exactly one of --env NAME or --layout FILE"),
])
def test_errors_exit_2_and_write_nothing(extra, message, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--budget", "smoke", "--out", str(out), "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_layout_exits_2(tmp_path, capsys):
    layout = tmp_path / "bad.txt"
    layout.write_text("#S.S#\n")
    assert main(["train", "--layout", str(layout), "--budget", "smoke", "--out", str(tmp_path / "o")]) == 2
    assert "2 start cells" in capsys.readouterr().err


TINY_ROOM = "#####\n#S..#\n#...#\n#####\n"  # 2 x 3 free cells, the furthest 2 steps from s0


def test_a_tiny_room_trains_on_its_defaults(tmp_path):
    layout = tmp_path / "tiny.txt"
    layout.write_text(TINY_ROOM)
    out = tmp_path / "run"
    assert main(["train", "--layout", str(layout), "--budget", "smoke", "--out", str(out), "--quiet"]) == 0
    assert np.load(out / "embedding.npy").shape == (6, 2)
    meta = json.loads((out / "config.json").read_text())
    assert meta["config"]["skill_length"] <= meta["config"]["horizon"]
    assert meta["source"] == source_fingerprint()  # the code that trained it


def test_a_set_that_breaks_the_layout_defaults_exits_2_before_anything_is_written(tmp_path, capsys):
    layout = tmp_path / "tiny.txt"
    layout.write_text(TINY_ROOM)
    out = tmp_path / "run"
    assert main(["train", "--layout", str(layout), "--budget", "smoke", "--set", "skill_length=30",
                 "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: skill_length (c=30) must be <= horizon (K=20)"
    assert not out.exists()


def test_a_run_that_fails_before_its_first_checkpoint_leaves_no_directory(tmp_path, monkeypatch):
    from erl_lite import experiments

    def broken(*args, **kwargs):
        raise RuntimeError("trainer broke")

    monkeypatch.setattr(experiments, "train", broken)
    out = tmp_path / "run"
    with pytest.raises(RuntimeError, match="trainer broke"):
        main(["train", "--env", "umaze", "--budget", "smoke", "--out", str(out), "--quiet"])
    assert not out.exists()
    out.mkdir()  # a directory the user made is the user's: left in place
    with pytest.raises(RuntimeError, match="trainer broke"):
        main(["train", "--env", "umaze", "--budget", "smoke", "--out", str(out), "--quiet"])
    assert out.is_dir() and not any(out.iterdir())


@pytest.mark.parametrize("method", ["laprep", "allo"])
def test_seeds_together_give_each_seed_its_run_alone(method, tmp_path):
    together, alone = tmp_path / "together", tmp_path / "alone"
    assert main(["train", "--method", method, "--env", "umaze", "--budget", "smoke", "--seeds", "2,0",
                 "--out", str(together), "--quiet"]) == 0
    assert sorted(p.name for p in together.iterdir()) == ["seed-0", "seed-2"]
    assert main(["train", "--method", method, "--env", "umaze", "--budget", "smoke", "--seed", "0",
                 "--out", str(alone), "--quiet"]) == 0
    a, b = load_result(together / "seed-0"), load_result(alone)
    np.testing.assert_array_equal(a["embedding"], b["embedding"])
    np.testing.assert_array_equal(a["snapshots"], b["snapshots"])
    assert a["config"]["config"] == b["config"]["config"]
    prov = json.loads((together / "seed-2" / "provenance.json").read_text())["segments"][0]
    assert prov["status"] == "finished" and "seeds [2, 0] together" in prov["trainer"]
