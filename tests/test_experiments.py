import operator

import numpy as np

from erl_lite.experiments import get_run, get_runs, run_parallel, spec
from erl_lite.runs import RunStore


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


def test_run_parallel_returns_results_in_the_order_of_the_items():
    items = [3, 1, 4, 1, 5]
    assert run_parallel(operator.neg, items, processes=2, progress=False) == [-3, -1, -4, -1, -5]
    assert run_parallel(operator.neg, items, processes=1, progress=False) == [-3, -1, -4, -1, -5]
    assert run_parallel(operator.neg, [], progress=False) == []
