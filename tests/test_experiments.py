import operator
import os
import re

import numpy as np
import pytest

from erl_lite.experiments import (MAX_TOGETHER, get_run, get_runs, jobs_of, make_config, run_id, run_parallel, spec,
                                  together_key)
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


def test_seeds_of_one_config_train_together_and_store_what_each_seed_gives_alone(tmp_path):
    # the store's gridworld ERL runs come from erl_lite.seeds_together: a seed trained in a group of
    # seeds (one process, or cut across two) is stored bit for bit as the same seed trained alone
    specs = [spec("erl", "umaze", seed=s, budget="smoke") for s in (0, 1, 2)]
    together = get_runs(specs, processes=1, progress=False, store=RunStore(tmp_path / "together"))
    split = get_runs(specs, processes=2, progress=False, store=RunStore(tmp_path / "split"))
    for s, a, b in zip(specs, together, split):
        alone = get_run("erl", "umaze", seed=s["seed"], budget="smoke", progress=False,
                        store=RunStore(tmp_path / f"alone{s['seed']}"))
        for r in (a, b):
            assert np.array_equal(r["embedding"], alone["embedding"])
            assert np.array_equal(r["snapshots"], alone["snapshots"])
        assert a["config"]["config"]["seed"] == s["seed"]
    assert not np.array_equal(together[0]["embedding"], together[1]["embedding"])


def test_laprep_and_allo_runs_stored_together_are_the_runs_trained_alone(tmp_path):
    specs = [spec("laprep", "umaze", seed=0, budget="smoke"), spec("allo", "umaze", seed=1, budget="smoke", dim=2),
             spec("laprep", "umaze", prior="uniform", seed=2, budget="smoke", dim=3)]
    together = get_runs(specs, processes=1, progress=False, store=RunStore(tmp_path / "together"))
    for s, r in zip(specs, together):
        s = dict(s)
        alone = get_run(s.pop("method"), s.pop("env"), progress=False, store=RunStore(tmp_path / "alone"), **s)
        assert np.array_equal(r["embedding"], alone["embedding"])
        assert [h["loss"] for h in r["history"]] == [h["loss"] for h in alone["history"]]


def test_missing_runs_go_in_jobs_of_one_config_and_fill_the_workers():
    def missing(*specs):
        return [(s, make_config(**s)) for s in specs]

    seeds = [spec("erl", "umaze", seed=s, budget="smoke") for s in range(7)]
    other = spec("erl", "umaze", seed=0, budget="smoke", boredom_weight=0.0)
    lap = spec("laprep", "umaze", seed=0, budget="smoke")
    jobs = jobs_of(missing(*seeds, other, lap), processes=2)
    # the seven seeds in jobs of at most MAX_TOGETHER; beta' = 0 and Lap-rep alone
    assert sorted(len(j) for j in jobs) == [1, 1, 7 - MAX_TOGETHER, MAX_TOGETHER]
    for job in jobs:
        assert len({together_key(s["method"], c) for s, c in job}) == 1
    assert sorted(s["seed"] for j in jobs if len(j) > 1 or j[0][0] in seeds for s, _ in j) == list(range(7))
    # Lap-rep and ALLO runs of one length and horizon go together, whatever their maze, prior or d
    allo = spec("allo", "umaze", prior="uniform", seed=3, budget="smoke", dim=2)
    assert together_key("laprep", make_config(**lap)) == together_key("allo", make_config(**allo))
    assert together_key("laprep", make_config(**lap)) != together_key("laprep", make_config(**dict(lap, num_updates=9)))
    assert together_key("erl", make_config(**spec("erl", "pointmaze", budget="smoke"))) is None
    # one group and two workers: cut in two; longest first
    jobs = jobs_of(missing(*seeds[:3]), processes=2)
    assert [len(j) for j in jobs] == [2, 1]
    long = spec("erl", "tmaze", seed=0, budget="smoke", num_updates=50)
    assert jobs_of(missing(lap, long), processes=1)[0][0][0] is long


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


def _pid_and_variable(name):
    return os.getpid(), os.environ.get(name)


def test_run_parallel_keeps_its_workers_until_what_they_inherited_changes_or_an_error(monkeypatch):
    from erl_lite.executors import shutdown_workers

    monkeypatch.setenv("ERL_TEST_VARIABLE", "a")
    first = run_parallel(_pid_and_variable, ["ERL_TEST_VARIABLE"] * 4, processes=2, progress=False)
    again = run_parallel(_pid_and_variable, ["ERL_TEST_VARIABLE"] * 4, processes=2, progress=False)
    pids = {p for p, _ in first}
    assert os.getpid() not in pids and {p for p, _ in again} <= pids  # the same workers, kept
    assert {v for _, v in first + again} == {"a"}
    monkeypatch.setenv("ERL_TEST_VARIABLE", "b")  # a worker started before this would not see it
    changed = run_parallel(_pid_and_variable, ["ERL_TEST_VARIABLE"] * 4, processes=2, progress=False)
    assert {v for _, v in changed} == {"b"} and not {p for p, _ in changed} & pids
    with pytest.raises(ValueError):  # an error in a worker stops the workers; the next call has new ones
        run_parallel(int, ["1", "x", "2", "3"], processes=2, progress=False)
    after = run_parallel(_pid_and_variable, ["ERL_TEST_VARIABLE"] * 4, processes=2, progress=False)
    assert not {p for p, _ in after} & {p for p, _ in changed} and {v for _, v in after} == {"b"}
    shutdown_workers()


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


def test_only_runs_of_one_together_key_train_together():
    from erl_lite import config as C
    from erl_lite.experiments import train_together

    lap = C.laprep_preset("umaze", "smoke")
    with pytest.raises(ValueError, match="one together_key"):  # two lengths
        train_together(["laprep", "laprep"], [lap, C.replace(lap, num_updates=8)], progress=False)
    with pytest.raises(ValueError, match="one together_key"):  # ERL beside Lap-rep
        train_together(["erl", "laprep"], [C.erl_preset("umaze", "smoke"), lap], progress=False)
    with pytest.raises(ValueError, match="one together_key"):  # MuJoCo runs train one at a time
        train_together(["erl"], [C.erl_preset("pointmaze", "smoke")], progress=False)
