import operator
import re

import numpy as np
import pytest

from erl_lite.experiments import get_run, get_runs, make_config, run_id, run_parallel, spec
from erl_lite.runs import RunStore, load_result, source_fingerprint


def test_parallel_runs_come_back_in_the_order_asked_and_equal_serial_ones(tmp_path):
    # trained two processes at a time, longest first; returned in the order of the specs
    specs = [spec("erl", "umaze", seed=0, budget="smoke"),
             spec("laprep", "tmaze", seed=1, budget="smoke"),
             spec("erl", "tmaze", seed=2, budget="smoke", num_updates=6)]
    runs = get_runs(specs, processes=2, progress=False, store=RunStore(tmp_path / "parallel"))
    for s, r in zip(specs, runs):
        s = dict(s)
        method, env = s.pop("method"), s.pop("env")
        assert r["config"]["method"] == method and r["config"]["config"]["env"] == env
        assert r["config"]["config"]["seed"] == s["seed"]
        serial = get_run(method, env, progress=False, store=RunStore(tmp_path / "serial"), **s)
        assert np.array_equal(r["embedding"], serial["embedding"])


def test_run_id_names_the_directory_a_run_is_stored_in(tmp_path):
    store = RunStore(tmp_path)
    a, b = spec("laprep", "tmaze", seed=1, budget="smoke"), spec("laprep", "tmaze", seed=2, budget="smoke")
    get_runs([a], processes=1, progress=False, store=store)
    assert [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")] == [run_id(a, store)]
    assert run_id(a, store) != run_id(b, store) and run_id(a, store).startswith("laprep-")


def test_run_parallel_returns_results_in_the_order_of_the_items():
    items = [3, 1, 4, 1, 5]
    assert run_parallel(operator.neg, items, processes=2, progress=False) == [-3, -1, -4, -1, -5]
    assert run_parallel(operator.neg, items, processes=1, progress=False) == [-3, -1, -4, -1, -5]
    assert run_parallel(operator.neg, [], progress=False) == []


def test_a_truncated_stored_run_is_named_retrained_and_never_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path / "store"))
    specs = [spec("erl", "tmaze", seed=1, budget="smoke")]
    [first] = get_runs(specs, processes=1, progress=False)
    assert first["config"]["source"] == source_fingerprint()
    path = RunStore().path(make_config("erl", "tmaze", seed=1, budget="smoke"), "erl")
    emb = path / "embedding.npy"
    emb.write_bytes(emb.read_bytes()[:100])
    with pytest.raises(ValueError):
        load_result(path)  # what get_runs would have met
    with pytest.warns(RuntimeWarning, match=re.escape(f"damaged run {path} (embedding.npy has 100 bytes")):
        [again] = get_runs(specs, processes=1, progress=False)
    assert np.array_equal(again["embedding"], first["embedding"])  # trained again, same seed, same result
    assert np.array_equal(load_result(path)["embedding"], first["embedding"])
    [aside] = (tmp_path / "store" / "damaged").iterdir()
    assert (aside / "embedding.npy").stat().st_size == 100
