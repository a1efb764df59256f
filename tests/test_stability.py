"""The stability study's reading of its files: outcomes at a budget, verdicts per group, agreement."""
import json

import pytest

from erl_lite.envs.gridworld import GridWorld
from erl_lite.evaluate import fig3, stability
from erl_lite.evaluate import verdict as V


def study_file(maze, kernels, finals, reach_at=50):
    """Seeds 0-9: rank 0 at update 50, ``finals[seed]`` at 100; reach ``reach_at`` steps at 50, 0 at 100."""
    return dict(maze=maze, kernels=kernels, histories={
        str(s): dict(update=[50, 100], dynamics_rank=[0.0, r], reach=[reach_at, 0]) for s, r in enumerate(finals)})


def test_outcomes_are_the_rank_at_the_budget_and_the_best_reach_up_to_it():
    env = GridWorld.from_name("umaze")
    furthest = env.distances(env.start).max()
    data = study_file("umaze", "AVX2", [0.95] * 10, reach_at=int(furthest))
    got = stability.outcomes(data, 100)
    assert got[3] == (0.95, 1.0)
    assert stability.outcomes(data, 50)[3] == (0.0, 1.0)
    with pytest.raises(ValueError):
        stability.outcomes(data, 75)


def test_seeds_and_kernels_agree_only_with_the_same_class_and_each_estimate_in_the_other_interval(tmp_path):
    furthest = int(GridWorld.from_name("umaze").distances(GridWorld.from_name("umaze").start).max())
    good = study_file("umaze", "AVX2", [0.99] * 10, furthest)
    half = study_file("umaze", "DEFAULT", [0.99] * 5 + [0.3] * 5, furthest)
    for i, d in enumerate((good, half)):
        (tmp_path / f"umaze-{i}.json").write_text(json.dumps(d))
    study = stability.load(tmp_path)
    rows = stability.table(study, {"umaze": [100]})
    by = {(r["kernels"], r["group"]): r["verdict"] for r in rows}
    assert by["AVX2", "seeds 0-9"].status == V.REPRODUCES
    assert by["DEFAULT", "seeds 0-4"].status == V.REPRODUCES and by["DEFAULT", "seeds 5-9"].status == V.FAILS
    (agree,) = stability.agreement(rows)
    assert agree["seeds agree (AVX2)"] is True
    assert agree["seeds agree (DEFAULT)"] is False
    assert agree["kernels agree"] is False
    assert "inconclusive at 10 seeds" in stability.report(study, {"umaze": [100]})


def test_figure_3s_main_check_is_the_rank_and_the_reach_is_beside_it():
    assert fig3.seed_orders_maze(0.9) and not fig3.seed_orders_maze(0.89)
    assert fig3.seed_explores_maze(0.95) and not fig3.seed_explores_maze(0.9)
    status, per = fig3.verdict({"umaze": ([0.99] * 5, [1.0] * 5), "tmaze": ([0.99] * 3, [1.0] * 3)})
    assert status == V.INCONCLUSIVE and per["umaze"]["orders"].status == V.REPRODUCES
    status, per = fig3.verdict({"umaze": ([0.99] * 5, [0.5] * 5)})  # ordered, but not reached in one batch
    assert status == V.REPRODUCES and per["umaze"]["explores"].status == V.FAILS


def test_the_rate_curve_counts_the_seeds_that_order_the_maze_at_each_budget():
    furthest = int(GridWorld.from_name("umaze").distances(GridWorld.from_name("umaze").start).max())
    # seed s reaches rank 0.99 from update 100 * (s + 1) on; every seed has explored the whole maze
    data = dict(maze="umaze", kernels="AVX2", histories={
        str(s): dict(update=list(range(100, 1100, 100)),
                     dynamics_rank=[0.99 if u >= 100 * (s + 1) else 0.5 for u in range(100, 1100, 100)],
                     reach=[furthest] * 10) for s in range(10)})
    curve = stability.rate_curve(data, every=100)
    assert curve["rate"].tolist() == [(k + 1) / 10 for k in range(10)]
    assert (curve["low"] <= curve["rate"]).all() and (curve["rate"] <= curve["high"]).all()
    # 9 of 10 is the first count whose Wilson interval lies above one half
    assert stability.decided_from(curve) == 900


def test_the_sentence_at_a_budget_names_each_kernels_rate_and_skips_a_budget_not_logged():
    data = dict(study_file("umaze", "AVX2", [0.99] * 9 + [0.5]), git_commit="0123456789", machine="x86_64",
                updates=100)
    text = stability.at_budget({("umaze", "AVX2"): data}, "umaze", 100)
    assert "AVX2 kernels 9 of 10 seeds" in text and "failure rate 10%" in text and "`0123456`" in text
    assert stability.at_budget({("umaze", "AVX2"): data}, "umaze", 4) == ""


def test_both_kernels_pool_into_one_set_of_runs():
    furthest = int(GridWorld.from_name("umaze").distances(GridWorld.from_name("umaze").start).max())
    study = {("umaze", "AVX2"): study_file("umaze", "AVX2", [0.99] * 9 + [0.5], furthest),
             ("umaze", "DEFAULT"): study_file("umaze", "DEFAULT", [0.99] * 8 + [0.5] * 2, furthest)}
    both = stability.pooled(study, "umaze", 100)
    assert both["runs"] == 20 and both["verdict"].successes == 17 and both["verdict"].status == V.REPRODUCES
    assert stability.pooled({("umaze", "AVX2"): study[("umaze", "AVX2")]}, "umaze", 100) is None


def verdicts_file(folder, seeds, kernels, figures, per_seed=None, budget="book"):
    """A verdicts study file: {figure: (class, {check: Verdict})}, ``per_seed`` {figure: numbers}."""
    per_seed = per_seed or {}
    data = dict(seeds=list(seeds), kernels=kernels, budget=budget, figures={
        f: dict(status=status, checks={k: v.to_dict() for k, v in checks.items()}, per_seed=per_seed.get(f, {}),
                git_commit="abcdef0123", machine="x86_64, 2 cores")
        for f, (status, checks) in figures.items()})
    (folder / f"verdicts-seeds-{seeds[0]}-{seeds[-1]}-{kernels.lower()}.json").write_text(json.dumps(data))


def test_the_verdict_study_compares_seeds_under_one_kernel_and_kernels_on_the_same_seeds(tmp_path):
    high = V.rate_verdict([True] * 5)  # 5 of 5: reproduces, [0.57, 1]
    low = V.rate_verdict([True] * 3 + [False] * 2)  # 3 of 5: inconclusive, [0.23, 0.88]
    verdicts_file(tmp_path, range(0, 5), "AVX2", {"fig3": (high.status, {"umaze": high})})
    verdicts_file(tmp_path, range(5, 10), "AVX2", {"fig3": (low.status, {"umaze": low})})
    verdicts_file(tmp_path, range(0, 5), "DEFAULT", {"fig3": (high.status, {"umaze": high})})
    verdicts_file(tmp_path, range(5, 10), "DEFAULT", {})  # nothing computed yet
    study = stability.load_verdicts(tmp_path)
    assert stability.load(tmp_path) == {}  # the verdicts files are not Figure 3's history files
    assert set(study) == {(f"seeds {a}-{b}", k) for a, b in ((0, 4), (5, 9)) for k in ("AVX2", "DEFAULT")}
    pairs = stability.verdict_pairs(study)
    assert len(pairs) == 4 and all((a[0] == b[0]) != (a[1] == b[1]) for a, b in pairs)  # never both changed
    rows = {(r["a"], r["b"]): r for r in stability.verdict_agreement(study)}
    assert set(rows) == {(("seeds 0-4", "AVX2"), ("seeds 0-4", "DEFAULT")),
                         (("seeds 0-4", "AVX2"), ("seeds 5-9", "AVX2"))}  # pairs that both hold fig3
    kernels = rows[("seeds 0-4", "AVX2"), ("seeds 0-4", "DEFAULT")]
    assert kernels["agree"] and kernels["same_class"] and kernels["inside"] and kernels["decided"]
    seeds = rows[("seeds 0-4", "AVX2"), ("seeds 5-9", "AVX2")]
    assert seeds["agree"] is False and not seeds["same_class"] and not seeds["decided"]
    assert seeds["inside"] is False  # and 1.0 lies outside 3 of 5's [0.23, 0.88]
    assert isinstance(study["seeds 0-4", "AVX2"]["figures"]["fig3"]["checks"]["umaze"], V.Verdict)


def test_the_study_verdict_pools_every_file_of_the_budget(tmp_path):
    from erl_lite.evaluate import main_checks

    ranks = {(0, 5): [0.95, 0.95, 0.5, 0.95, 0.95], (5, 10): [0.95] * 5}
    for (lo, hi), r in ranks.items():
        for kernels in ("AVX2", "DEFAULT"):
            status, checks = main_checks.from_per_seed("fig3", {"umaze": r})
            verdicts_file(tmp_path, range(lo, hi), kernels, {"fig3": (status, checks)}, {"fig3": {"umaze": r}})
    verdicts_file(tmp_path, range(10, 15), "AVX2", {"fig3": (V.FAILS, {})}, {"fig3": {"umaze": [0.1] * 5}},
                  budget="smoke")  # another budget: not pooled
    got = stability.study_verdict("fig3", "book", tmp_path)
    assert got["checks"]["umaze"].n == 20 and got["checks"]["umaze"].successes == 18
    assert got["status"] == V.REPRODUCES and "`abcdef0`" in got["source"] and "seeds 5-9 under DEFAULT" in got["variations"]
    assert stability.study_verdict("fig9", "book", tmp_path) is None
    assert stability.study_verdict("fig3", "book", tmp_path / "absent") is None


def test_the_builds_runs_join_the_study_and_its_own_seeds_are_not_counted_twice(tmp_path):
    from erl_lite.evaluate import main_checks

    for (lo, hi), kernels in (((0, 5), "AVX2"), ((5, 10), "AVX2"), ((0, 5), "DEFAULT")):
        r = [0.95] * 5
        status, checks = main_checks.from_per_seed("fig3", {"umaze": r})
        verdicts_file(tmp_path, range(lo, hi), kernels, {"fig3": (status, checks)}, {"fig3": {"umaze": r}})
    build = dict(per_seed={"umaze": [0.5, 0.5, 0.95, 0.95, 0.95]}, seeds=(0, 1, 2, 3, 4), kernels="AVX2")
    got = stability.study_verdict("fig3", "book", tmp_path, build=build)
    v = got["checks"]["umaze"]
    assert v.n == 15 and v.successes == 13  # the build's 5 and the two other files' 10, not seeds 0-4 AVX2 again
    assert got["variations"].startswith("this build's seeds 0-4 under AVX2 kernels, ")
    assert "seeds 0-4 under AVX2" not in got["source"]
