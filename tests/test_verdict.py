"""Verdicts over seeds: the Wilson interval against its closed form, the classes at their edges."""
import math

import numpy as np
import pytest

from erl_lite.evaluate import verdict as V


def wilson_closed_form(k, n, z=1.959963984540054):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@pytest.mark.parametrize("k,n", [(0, 3), (3, 3), (4, 5), (7, 10), (10, 10), (13, 40)])
def test_the_wilson_interval_is_its_closed_form_and_stays_in_the_unit_interval(k, n):
    low, high = V.wilson(k, n)
    assert (low, high) == pytest.approx(wilson_closed_form(k, n), abs=1e-12)
    assert 0.0 <= low <= k / n <= high <= 1.0


def test_a_rate_reproduces_only_when_its_interval_lies_above_one_half():
    assert V.rate_verdict([True] * 3).status == V.INCONCLUSIVE  # 3 of 3: [0.44, 1]
    assert V.rate_verdict([True] * 5).status == V.REPRODUCES  # 5 of 5: [0.57, 1]
    assert V.rate_verdict([True] * 8 + [False] * 2).status == V.INCONCLUSIVE  # [0.49, 0.94]
    assert V.rate_verdict([True] * 9 + [False]).status == V.REPRODUCES
    assert V.rate_verdict([False] * 5).status == V.FAILS
    v = V.rate_verdict([True, False, True, True])
    assert (v.successes, v.n, v.estimate) == (3, 4, 0.75)
    assert v.label == "inconclusive at 4 seeds"
    with pytest.raises(ValueError):
        V.rate_verdict([])


def test_the_seeds_needed_are_the_fewest_at_which_the_measured_rate_decides():
    for rate in (0.7, 0.8, 0.25):
        n = V.seeds_to_decide_rate(rate)
        decided = [V.rate_verdict([True] * round(rate * m) + [False] * (m - round(rate * m))).status != V.INCONCLUSIVE
                   for m in range(1, n + 1)]
        assert decided[-1] and not any(decided[:-1])
    assert V.seeds_to_decide_rate(0.5) is None
    assert V.rate_verdict([True] * 5 + [False] * 5).seeds_needed is None


def test_a_mean_is_decided_by_its_bootstrap_interval_against_the_margin():
    clear = V.mean_verdict([0.10, 0.20, 0.15, 0.05, 0.12])
    assert clear.status == V.REPRODUCES and clear.low <= clear.estimate <= clear.high
    assert V.mean_verdict([-0.1, -0.2, -0.15]).status == V.FAILS
    unclear = V.mean_verdict([0.3, -0.2, 0.1, -0.1, 0.05])
    assert unclear.status == V.INCONCLUSIVE and unclear.seeds_needed > 5
    assert V.mean_verdict([0.3, -0.2, 0.1, -0.1, 0.05]) == unclear  # a fixed generator: the same numbers again
    assert V.mean_verdict([1.0, 1.0, 1.0], margin=0.5).status == V.REPRODUCES  # no spread: the interval is the point
    assert V.mean_verdict([0.2, 0.3, 0.25], margin=0.5).status == V.FAILS
    one = V.mean_verdict([0.1])  # one seed: nothing to resample
    assert one.status == V.INCONCLUSIVE and "no interval" in one.describe()
    with pytest.raises(ValueError):
        V.mean_verdict([0.1, np.nan])


def test_a_claim_of_several_checks_reproduces_only_if_every_check_does():
    yes, no, maybe = V.rate_verdict([True] * 5), V.rate_verdict([False] * 5), V.rate_verdict([True] * 3)
    assert V.all_of([yes, yes]) == V.REPRODUCES
    assert V.all_of([yes, maybe]) == V.INCONCLUSIVE
    assert V.all_of([yes, maybe, no]) == V.FAILS


def test_a_difference_of_two_sets_of_runs_is_decided_by_its_bootstrap_interval():
    ours, theirs = [0.9, 0.95, 1.0, 0.92], [0.4, 0.5, 0.45]
    v = V.difference_verdict(ours, theirs, margin=0.1)
    assert v.status == V.REPRODUCES and v.estimate == pytest.approx(np.mean(ours) - np.mean(theirs))
    assert v.low <= v.estimate <= v.high
    assert V.difference_verdict(theirs, ours).status == V.FAILS
    close = V.difference_verdict([0.5, 0.7, 0.6], [0.55, 0.65, 0.5], margin=0.1)
    assert close.status == V.INCONCLUSIVE and close.seeds_needed is not None
    one = V.difference_verdict(ours, [0.4])  # one seed: nothing to resample
    assert one.status == V.INCONCLUSIVE and "no interval" in one.describe()
    with pytest.raises(ValueError):
        V.difference_verdict([], ours)


def test_the_ablation_verdicts_compare_erl_with_beta_zero_per_maze():
    from erl_lite.evaluate import fig9_fig10

    def runs(reach, rank):
        return {s: {"reach_fraction": a, "dynamics_rank": b} for s, (a, b) in enumerate(zip(reach, rank))}

    summary = {"umaze": {"default": runs([1.0, 1.0, 0.98], [0.99, 0.98, 0.99]),
                         "ablation": runs([0.5, 0.6, 0.55], [0.97, 0.99, 0.98])},
               "tmaze": {"default": runs([1.0, 1.0, 1.0], [0.95, 0.96, 0.97]), "ablation": runs([0.6], [0.5])}}
    status, per = fig9_fig10.verdict(summary, "fig9")
    assert per["umaze"]["reach_fraction"].status == V.REPRODUCES  # stops short by about 0.44
    assert per["umaze"]["dynamics_rank"].status == V.FAILS  # the ranks are within 0.05
    assert per["tmaze"]["reach_fraction"].status == V.INCONCLUSIVE  # one beta' = 0 seed
    assert status == V.INCONCLUSIVE
    status10, per10 = fig9_fig10.verdict({"umaze": summary["umaze"]}, "fig10")
    assert status10 == V.FAILS and list(per10["umaze"]) == ["dynamics_rank"]
    with pytest.raises(ValueError):
        fig9_fig10.verdict(summary, "fig11")


def test_the_bootstrap_band_of_a_rate_stays_inside_the_seeds_range():
    ys = np.array([[0.0, 1.0, 1.0], [1.0, 1.0, 0.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    low, high = V.bootstrap_band(ys)
    mean = ys.mean(0)
    assert ((ys.min(0) <= low) & (low <= mean) & (mean <= high) & (high <= ys.max(0))).all()
    assert (high <= 1.0).all()  # mean 0.8 with sd 0.45: the normal band would reach 1.19
    one_low, one_high = V.bootstrap_band(ys[:1])
    assert (one_low == ys[0]).all() and (one_high == ys[0]).all()
