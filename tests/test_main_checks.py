"""The main checks of the gridworld claims (erl_lite.evaluate.main_checks) on inputs whose class is known."""
import numpy as np
import pytest

from erl_lite.evaluate import main_checks as M
from erl_lite.evaluate import verdict as V

SEEDS = 5


def curves(diffs: dict) -> dict:
    """Fake evaluation curves: per maze, ours' final return is Lap-rep's plus ``diffs[maze]`` on every
    seed, with a seed-to-seed spread of 0.01."""
    rng = np.random.default_rng(0)
    out = {}
    for maze, d in diffs.items():
        base = rng.normal(0.5, 0.01, SEEDS)
        out[maze, "laprep"] = [{"return": np.full(20, b)} for b in base]
        out[maze, "erl"] = [{"return": np.full(20, b + d)} for b in base]
    return out


@pytest.mark.parametrize("diffs, status", [
    ({"umaze": 0.2, "tmaze": 0.2}, V.REPRODUCES),
    ({"umaze": 0.2, "tmaze": -0.2}, V.FAILS),
    ({"umaze": 0.2, "tmaze": 0.0}, V.INCONCLUSIVE),
])
def test_figures_4_and_5_need_ours_above_laprep_in_every_maze(diffs, status):
    got, per = M.fig4_fig5(curves(diffs))
    assert got == status and set(per) == set(diffs)
    for maze, d in diffs.items():
        assert per[maze].estimate == pytest.approx(d, abs=1e-9)


def shaping_result(success: dict) -> dict:
    """A fake reward-shaping result: every seed of ``variant`` succeeds at ``success[variant]`` plus noise."""
    rng = np.random.default_rng(1)
    variants = list(success)
    rows = np.concatenate([np.clip(success[v] + rng.normal(0, 0.02, (SEEDS, 10)), 0, 1) for v in variants])
    return {"variants": variants, "success": rows,
            "seeds": [s for _ in variants for s in range(SEEDS)]}


def test_figure_7_compares_ours_dense_and_mix_with_the_sparse_task_reward():
    good = shaping_result({"erl-dense": 0.9, "erl-mix": 0.9, "l2": 0.2, "sparse": 0.1})
    bad = shaping_result({"erl-dense": 0.05, "erl-mix": 0.9, "l2": 0.8, "sparse": 0.4})
    status, per = M.fig7({"umaze": good, "tmaze": good})
    assert status == V.REPRODUCES and len(per) == 2 * len(M.FIG7_MAIN)
    status, per = M.fig7({"umaze": good, "tmaze": bad})
    assert status == V.FAILS and per["tmaze: erl-dense vs sparse"].status == V.FAILS


def test_appendix_c_counts_the_seeds_whose_skills_start_random_and_sharpen():
    good = {"ratio": [0.95, 0.5], "entropy_low": [1.3, 0.6]}
    flat = {"ratio": [0.5, 0.95], "entropy_low": [1.3, 0.6]}  # nearer 1 late: not Appendix C's picture
    assert M.appendix_c_seed(good) and not M.appendix_c_seed(flat)
    assert not M.appendix_c_seed({"ratio": [0.95, 0.5], "entropy_low": [0.6, 1.3]})
    status, per = M.appendix_c({s: good for s in range(10)})
    assert status == V.REPRODUCES and per["umaze"].successes == 10
    status, per = M.appendix_c({s: (good if s < 5 else flat) for s in range(10)})
    assert status == V.INCONCLUSIVE and per["umaze"].seeds_needed is None  # exactly at one half


def test_an_unknown_figure_is_a_one_line_error():
    with pytest.raises(ValueError, match="unknown figure 'fig6'"):
        M.compute("fig6", (0, 1), "smoke")


def test_compute_gives_every_figures_check_on_the_seeds_asked_for(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path))
    out = M.compute("fig3", (3, 4), "smoke")
    assert out["status"] in V.CLASSES and out["status"] == M.from_per_seed("fig3", out["per_seed"])[0]
    assert set(out["checks"]) == {"umaze", "tmaze", "fourrooms"}
    assert all(c["n"] == 2 for c in out["checks"].values())
    assert all(len(v) == 2 for v in out["per_seed"].values())


def hierarchy_result(ours, dco) -> dict:
    """Fake Figure 8 curves: each seed's success at ``ours`` / ``dco`` (a number, or one per seed) plus noise."""
    rng = np.random.default_rng(2)
    success = np.concatenate([np.clip(np.broadcast_to(np.asarray(p, float)[..., None], (SEEDS, 30))
                                      + rng.normal(0, 0.02, (SEEDS, 30)), 0, 1) for p in (ours, dco)])
    return {"agents": [(v, s) for v in ("ours", "dco") for s in range(SEEDS)], "success": success}


def test_figure_8_needs_ours_above_one_half_and_dco_below_it_in_every_maze():
    status, per = M.fig8({"umaze": hierarchy_result(0.9, 0.1), "tmaze": hierarchy_result(0.8, 0.2)})
    assert status == V.REPRODUCES and per["tmaze: DCO below 0.5"].estimate == pytest.approx(0.3, abs=0.02)
    status, per = M.fig8({"umaze": hierarchy_result(0.9, 0.1), "tmaze": hierarchy_result(0.8, 0.9)})
    assert status == V.FAILS and per["tmaze: DCO below 0.5"].status == V.FAILS  # DCO succeeds: the claim fails
    status, _ = M.fig8({"umaze": hierarchy_result(0.9, [0.1, 0.9, 0.2, 0.8, 0.5])})  # DCO's seeds around 0.5
    assert status == V.INCONCLUSIVE


def test_figure_8_without_dco_can_fail_but_never_reproduce():
    ours_only = hierarchy_result(0.9, 0.1)
    keep = [i for i, (v, _) in enumerate(ours_only["agents"]) if v == "ours"]
    ours_only = {"agents": [ours_only["agents"][i] for i in keep], "success": ours_only["success"][keep]}
    status, per = M.fig8({"antmaze": ours_only})
    assert status == V.INCONCLUSIVE and list(per) == ["antmaze: ours above 0.5"]
    failing = {"agents": ours_only["agents"], "success": ours_only["success"] * 0.05}
    assert M.fig8({"antmaze": failing})[0] == V.FAILS


def test_section_3_needs_the_uniform_prior_above_the_non_uniform_by_the_margin_for_both_methods():
    seeds = np.linspace(-0.01, 0.01, SEEDS)
    ranks = {(n, "umaze", "uniform"): 0.99 + seeds for n in ("eq. (4)", "Lap-rep")}
    ranks.update({(n, "umaze", "nonuniform"): 0.3 + seeds for n in ("eq. (4)", "Lap-rep")})
    status, per = M.sec3(ranks)
    assert status == V.REPRODUCES and per["umaze: Lap-rep"].estimate == pytest.approx(0.69)
    ranks["Lap-rep", "umaze", "nonuniform"] = 0.97 + seeds  # lost 0.02 only: below the margin
    status, per = M.sec3(ranks)
    assert status == V.FAILS and per["umaze: eq. (4)"].status == V.REPRODUCES
    assert M.sec3({k: v[:1] for k, v in ranks.items()})[0] == V.INCONCLUSIVE  # one seed: no interval


def test_the_seeds_of_several_study_files_pool_into_one_check():
    # seeds 0-4 order 2 of 5 runs, seeds 5-9 all 5: neither decides; together 7 of 10 do not either,
    # but 12 of 15 (a third file) do
    files = [{"figures": {"fig3": {"per_seed": {"umaze": r}}}} for r in
             ([0.95, 0.5, 0.3, 0.99, 0.2], [0.95] * 5, [0.95] * 5)]
    alone = [M.from_per_seed("fig3", f["figures"]["fig3"]["per_seed"]) for f in files[:2]]
    assert [a[0] for a in alone] == [V.INCONCLUSIVE, V.REPRODUCES]
    status, checks, n = M.pooled(files[:2], "fig3")
    assert n == 2 and checks["umaze"].successes == 7 and checks["umaze"].n == 10 and status == V.INCONCLUSIVE
    status, checks, n = M.pooled(files, "fig3")
    assert checks["umaze"].n == 15 and status == V.REPRODUCES
    assert M.pooled(files, "fig9") is None


def test_every_figure_reads_its_per_seed_numbers():
    rng = np.random.default_rng(3)
    five = lambda m: (m + rng.normal(0, 0.01, SEEDS)).tolist()  # noqa: E731
    per_seed = {
        "sec3": {"umaze: eq. (4), uniform": five(0.99), "umaze: eq. (4), nonuniform": five(0.2)},
        "fig3": {"umaze": five(0.95)},
        "fig4": {"umaze: erl": five(0.6), "umaze: laprep": five(0.4)},
        "fig5": {"umaze: erl": five(0.6), "umaze: laprep": five(0.4)},
        "fig7": {"umaze: erl-dense": five(0.9), "umaze: erl-mix": five(0.9), "umaze: sparse": five(0.1)},
        "fig8": {"umaze: ours": five(0.9), "umaze: dco": five(0.1)},
        "fig9": {"umaze: default": five(1.0), "umaze: ablation": five(0.5)},
        "fig10": {"umaze: default": five(0.95), "umaze: ablation": five(0.5)},
        "appendix_c": {"umaze": [True] * 5},
    }
    assert set(per_seed) == set(M.FIGURES) == set(M.MAIN_CHECKS)
    for figure, numbers in per_seed.items():
        assert M.from_per_seed(figure, numbers)[0] == V.REPRODUCES, figure
    with pytest.raises(ValueError, match="unknown figure"):
        M.from_per_seed("fig6", {})
