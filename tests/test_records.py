import glob
import shlex
from importlib import resources
from pathlib import Path

import pytest

from erl_lite import ERLConfig, GridWorld
from erl_lite.config import MAZE_PRESETS
from erl_lite.records import RECORD_FILES, data_dir, layout, load_record, sweep_setting, sweep_table

REPO = Path(__file__).resolve().parents[1]
STORED = {"erl_tuning": ["spiral.txt", "sweep.json", "tworooms.txt", "zigzag.txt"],
          "heldout": ["branches.txt", "runs.json", "threerooms.txt"]}


def test_the_records_are_package_resources():
    for record, names in STORED.items():
        for name in names:
            assert (resources.files("erl_lite") / "data" / record / name).is_file()
        assert sorted(p.name for p in data_dir(record).iterdir()) == names


def test_the_package_data_glob_covers_every_data_file():
    tomllib = pytest.importorskip("tomllib")
    patterns = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["erl_lite"]
    package = REPO / "erl_lite"
    shipped = {Path(p) for pattern in patterns for p in glob.glob(pattern, root_dir=package, recursive=True)}
    data = {p.relative_to(package) for p in (package / "data").rglob("*") if p.is_file()}
    assert len(data) == sum(map(len, STORED.values()))
    assert data <= shipped, sorted(map(str, data - shipped))


def test_every_layout_named_by_a_record_loads():
    sweep_layouts = {r["env"] for r in load_record("erl_tuning")["runs"] if r["env"].endswith(".txt")}
    heldout_layouts = {r["layout"] for r in load_record("heldout")["runs"]}
    assert sweep_layouts == {"spiral.txt", "tworooms.txt", "zigzag.txt"}
    assert heldout_layouts == {"branches.txt", "threerooms.txt"}
    for name in sweep_layouts | heldout_layouts:
        env = layout(name[:-4])
        assert env.name == name[:-4] and (env.distances(env.start) >= 0).all()


def test_recorded_reach_fits_the_maze():
    # reach is a BFS distance from s0 (of the last batch): at most the maze's furthest one
    for record in RECORD_FILES:
        for run in load_record(record)["runs"]:
            name = run.get("layout", run.get("env"))
            env = layout(name[:-4]) if name.endswith(".txt") else GridWorld.from_name(name)
            assert 0 <= run["reach"] <= env.distances(env.start).max(), (record, name)


def test_heldout_commands_name_layouts_that_exist():
    for run in load_record("heldout")["runs"]:
        argv = shlex.split(run["command"])
        path = REPO / argv[argv.index("--layout") + 1]
        assert path.is_file() and path.name == run["layout"]


def sweep_run(env="umaze", seed=0, horizon_factor=1, **config):
    """A sweep row at the book's defaults for ``env`` (``horizon_factor`` x the paper's K), then ``config``."""
    cfg, preset = ERLConfig(), MAZE_PRESETS.get(env, MAZE_PRESETS["umaze"])
    c = dict(prior="nonuniform", horizon=horizon_factor * preset["horizon"], boredom_norm="sq",
             boredom_scale=0.1, boredom_weight=2.0, entropy_hi=cfg.entropy_hi,
             hi_reward_scale=cfg.hi_reward_scale, p_rw=preset["p_rw"], p_reset=preset["p_reset"])
    c.update(config)
    return dict(env=env, seed=seed, config=c)


@pytest.mark.parametrize("run, setting", [
    (sweep_run(), "paper K, boredom_scale 0.1"),
    (sweep_run("tmaze", horizon_factor=2, boredom_scale=0.3), "2K, boredom_scale 0.3"),
    (sweep_run("fourrooms", horizon_factor=2, boredom_weight=0.0), "2K, beta'=0"),
    (sweep_run(horizon_factor=3), None),             # neither K nor 2K
    (sweep_run(prior="uniform"), None),
    (sweep_run(boredom_norm="l2"), None),
    (sweep_run(entropy_hi=0.1), None),               # another entropy bonus than the config's
    (sweep_run(hi_reward_scale=1.0), None),
    (sweep_run(p_rw=0.9), None),
    (sweep_run(p_reset=0.9), None),
    (sweep_run("spiral.txt"), None),                 # not a built-in maze
])
def test_sweep_setting_by_hand(run, setting):
    assert sweep_setting(run, ERLConfig()) == setting


def test_sweep_table_groups_by_setting_and_maze():
    runs = [sweep_run(seed=0), sweep_run(seed=1), sweep_run(seed=0, horizon_factor=2),
            sweep_run("tmaze", seed=2), sweep_run(seed=3, prior="uniform")]
    table = sweep_table({"runs": runs}, ERLConfig())
    assert table == {("paper K, boredom_scale 0.1", "umaze"): {0: runs[0], 1: runs[1]},
                     ("2K, boredom_scale 0.1", "umaze"): {0: runs[2]},
                     ("paper K, boredom_scale 0.1", "tmaze"): {2: runs[3]}}


def test_unknown_names_are_errors():
    with pytest.raises(ValueError, match="known records: erl_tuning, heldout"):
        load_record("tuning")
    with pytest.raises(ValueError, match="stored layouts: branches, spiral, threerooms, tworooms, zigzag"):
        layout("labyrinth")
