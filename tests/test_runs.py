import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import erl_lite
from erl_lite import ERLConfig, LapRepConfig, RunStore, runs
from erl_lite.runs import COMPLETE, config_hash, source_fingerprint, write_json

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


def test_hash_depends_on_the_cpu_kernels(monkeypatch):
    """A run under ATEN_CPU_CAPABILITY=default (other floats) is never read back as the native one."""
    native = runs.kernels()
    before = config_hash(ERLConfig())
    monkeypatch.setattr(runs, "kernels", lambda: "DEFAULT" if native != "DEFAULT" else "AVX2")
    assert config_hash(ERLConfig()) != before


def test_kernels_names_torchs_cpu_capability():
    import torch

    assert runs.kernels() == torch.backends.cpu.get_cpu_capability()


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


# --- the key follows the code: a copy of the package, edited, imported in a subprocess ------------
HASHES = ("import json, erl_lite; from erl_lite.runs import config_hash, source_fingerprint; "
          "print(json.dumps([erl_lite.__file__, source_fingerprint(), "
          "config_hash(erl_lite.ERLConfig()), config_hash(erl_lite.LapRepConfig())]))")


def edited_copy(where: Path, edits: dict) -> Path:
    """A copy of the package under ``where`` with ``edits`` {file: (old text, new text)} applied."""
    package = Path(erl_lite.__file__).resolve().parent
    shutil.copytree(package, where / "erl_lite", ignore=shutil.ignore_patterns("__pycache__"))
    for name, (old, new) in edits.items():
        path = where / "erl_lite" / name
        text = path.read_text()
        assert text.count(old) == 1, f"{name} no longer holds {old!r}: pick another edit"
        path.write_text(text.replace(old, new))
    return where


def test_the_key_changes_with_the_trainers_code_and_not_with_its_docstrings(tmp_path):
    copies = {
        "same": {},
        "docstrings": {"losses.py": ('"""Boredom term, eq. (5):', '"""Boredom term (reworded), eq. (5):'),
                       "erl.py": ("from __future__ import annotations\n",
                                  "from __future__ import annotations\n# a new comment\n\n")},
        "constant": {"losses.py": ("attract = 0.5 * ((phi_u - phi_v) ** 2)",  # the Laplacian objective's 1/2
                                   "attract = 0.25 * ((phi_u - phi_v) ** 2)")},
        "verdicts": {"evaluate/verdict.py": ("MOST = 0.5", "MOST = 0.6")},  # read when a chapter runs, not stored
    }
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    procs = {}
    for name, edits in copies.items():  # the three imports run side by side
        where = edited_copy(tmp_path / name, edits)
        procs[name] = subprocess.Popen([sys.executable, "-c", HASHES], cwd=where, text=True,
                                       env={**env, "PYTHONPATH": str(where)},
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out = {}
    for name, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, stderr
        out[name] = json.loads(stdout.strip().splitlines()[-1])
        assert Path(out[name][0]).is_relative_to(tmp_path / name)  # the copy was imported, not the package
    same, docstrings, constant = out["same"], out["docstrings"], out["constant"]
    assert docstrings[1:] == same[1:]
    assert out["verdicts"][1:] == same[1:]  # comments and docstrings keep every stored run (and the path is not in it)
    assert constant[1] != same[1]
    assert constant[2] != same[2] and constant[3] != same[3]  # a changed trainer: every config gets a new key


def test_the_key_changes_with_the_text_of_a_layout_file(tmp_path):
    layout = tmp_path / "room.txt"
    layout.write_text("#####\n#S..#\n#####\n")
    cfg = ERLConfig(env=str(layout), horizon=20, skill_length=10)
    before = config_hash(cfg)
    layout.write_text("#####\n#S.##\n#####\n")
    assert config_hash(cfg) != before
    layout.write_text("#####\n#S..#\n#####\n")
    assert config_hash(cfg) == before


def test_a_stored_run_records_its_files_and_the_source_fingerprint(tmp_path):
    path = RunStore(tmp_path).get_or_run(ERLConfig(), lambda out: (out / "a.txt").write_text("abc"))
    marker = json.loads((path / COMPLETE).read_text())
    assert marker["source"] == source_fingerprint() and marker["version"] == erl_lite.__version__
    abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"  # sha256("abc"), FIPS 180-2's example
    assert marker["files"]["a.txt"] == {"bytes": 3, "sha256": abc}
    assert set(marker["files"]) == {"a.txt", "config.json"}


# --- a damaged run is never loaded: set aside with a warning, trained again ------------------------
def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def same_size_garbage(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(b"x" + data[1:])


@pytest.mark.parametrize("name, damage, reason", [
    ("result.npy", truncate, "result.npy has 64 bytes, 128 when stored"),
    ("config.json", Path.unlink, "config.json is missing"),
    ("config.json", same_size_garbage, "config.json changed since it was stored"),
    (COMPLETE, lambda p: p.write_text("0.1.0\n"), "its COMPLETE marker has no readable file list"),
])
def test_a_damaged_run_is_set_aside_and_trained_again(name, damage, reason, tmp_path):
    store, cfg, calls = RunStore(tmp_path), ERLConfig(seed=5), []

    def run(out):
        calls.append(out)
        (out / "result.npy").write_bytes(bytes(range(128)))

    path = store.get_or_run(cfg, run)
    damage(path / name)
    with pytest.warns(RuntimeWarning, match=re.escape(f"damaged run {path} ({reason}")) as record:
        assert not store.has(cfg)
    assert len(record) == 1 and len(str(record[0].message).splitlines()) == 1
    [aside] = (tmp_path / "damaged").iterdir()  # kept for a look, out of the store's way
    assert aside.name.startswith(path.name + ".") and str(aside) in str(record[0].message)
    assert store.get_or_run(cfg, run) == path and len(calls) == 2
    assert (path / "result.npy").read_bytes() == bytes(range(128)) and store.has(cfg)
