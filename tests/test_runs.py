import dataclasses
import json

import pytest

from erl_lite import ERLConfig, LapRepConfig, RunStore, runs
from erl_lite.runs import config_hash, write_json

OTHER_CHOICE = {"env": "tmaze", "prior": "uniform", "boredom_norm": "l2"}  # a valid other value per str field


def other_value(cfg, field: dataclasses.Field):
    """A valid value of ``field`` different from ``cfg``'s."""
    value = getattr(cfg, field.name)
    if isinstance(value, str):
        return OTHER_CHOICE[field.name]  # a new str field fails here: add its other value above
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value / 2 if value else 0.5
    raise TypeError(f"no other value for {field.name}: {value!r}")


@pytest.mark.parametrize("cls", [ERLConfig, LapRepConfig])
def test_hash_depends_on_every_field(cls):
    base = cls()
    assert config_hash(base) == config_hash(cls())
    hashes = {config_hash(base)}
    for field in dataclasses.fields(cls):
        changed = dataclasses.replace(base, **{field.name: other_value(base, field)})
        assert config_hash(changed) not in hashes, field.name
        hashes.add(config_hash(changed))


def test_hash_depends_on_the_package_version(monkeypatch):
    before = config_hash(ERLConfig())
    monkeypatch.setattr(runs, "__version__", runs.__version__ + ".post1")
    assert config_hash(ERLConfig()) != before


def test_run_once_then_load(tmp_path):
    store = RunStore(tmp_path)
    calls = []

    def run(out):
        calls.append(out)
        (out / "result.txt").write_text("42")

    cfg = ERLConfig(seed=3)
    path = store.get_or_run(cfg, run)
    assert (path / "result.txt").read_text() == "42"
    assert json.loads((path / "config.json").read_text())["seed"] == 3
    assert store.get_or_run(cfg, run) == path and len(calls) == 1


def test_a_killed_run_leaves_nothing_that_loads(tmp_path):
    store = RunStore(tmp_path)
    cfg = ERLConfig(seed=4)

    def crash(out):
        (out / "half.txt").write_text("partial")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        store.get_or_run(cfg, crash)
    assert not store.has(cfg)
    assert list(tmp_path.iterdir()) == []  # the temporary directory is gone too
    # an incomplete directory in the final place (e.g. a machine crash) is not loaded
    store.path(cfg).mkdir()
    (store.path(cfg) / "half.txt").write_text("partial")
    assert not store.has(cfg)
    path = store.get_or_run(cfg, lambda out: (out / "ok.txt").write_text("ok"))
    assert sorted(p.name for p in path.iterdir()) == ["COMPLETE", "config.json", "ok.txt"]


def test_write_json_atomic(tmp_path):
    write_json(tmp_path / "a.json", {"x": 1})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1}
    with pytest.raises(TypeError):
        write_json(tmp_path / "a.json", {"x": object()})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_root_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path / "store"))
    assert RunStore().root == tmp_path / "store"
