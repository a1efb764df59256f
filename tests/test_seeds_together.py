import numpy as np
import pytest
import torch

from erl_lite.config import erl_preset, mujoco_preset, replace
from erl_lite.domains import collect
from erl_lite.envs.gridworld import GridWorld
from erl_lite.erl import train
from erl_lite.networks import MLP
from erl_lite.seeds_together import StackedMLP, collect_together, distinct_pairs, train_seeds

HISTORY_KEYS = {"update", "env_steps", "dynamics_rank", "reach", "coverage", "loss_rep",
                "loss_boredom", "entropy_hi", "entropy_low", "wall_s"}  # as tests/test_erl.py


def smoke(**overrides):
    return erl_preset("umaze", "smoke", **{"num_updates": 3, "num_snapshots": 2, "log_every": 1, **overrides})


def strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_collect_together_takes_each_seeds_own_steps():
    env = GridWorld.from_name("tmaze")
    rng = np.random.default_rng(3)
    S, N, c, L = 3, 5, 4, 3
    probs_hi = rng.dirichlet(np.ones(8), size=(S, env.n_states))
    probs_low = rng.dirichlet(np.ones(4), size=(S, env.n_states, 8))
    starts, is_rw = rng.integers(0, env.n_states, (S, N)), rng.random((S, N)) < 0.4
    states, dirs, actions = collect_together(env.transitions, starts, is_rw, probs_hi, probs_low, c, L,
                                             [np.random.default_rng(10 + i) for i in range(S)])
    for i in range(S):  # the same steps as the single-seed collector with seed i's generator
        alone = collect(env.transitions, starts[i], is_rw[i], probs_hi[i], probs_low[i], c, L,
                        np.random.default_rng(10 + i))
        np.testing.assert_array_equal(states[i], alone.states)
        np.testing.assert_array_equal(actions[i], alone.actions)
        np.testing.assert_array_equal(dirs[i][~is_rw[i]], alone.dirs[~is_rw[i]])


def test_stacked_mlp_is_each_seeds_mlp():
    mlps = [MLP(7, 4, 16, extra=2, generator=torch.Generator().manual_seed(s)) for s in range(3)]
    stacked = StackedMLP(mlps)
    extra = torch.randn(5, 2, generator=torch.Generator().manual_seed(9))
    table = stacked.table(extra)  # [S, 7 * 5, 4]
    rows = torch.randint(0, 35, (3, 64), generator=torch.Generator().manual_seed(1))  # rows s * 5 + e of the table
    states = rows // 5
    computed = stacked.rows(states, extra[rows % 5], [64] * 3)
    read = stacked.rows(states, extra[rows % 5], [64] * 3, (*stacked.activations(extra), rows))
    for i, m in enumerate(mlps):
        torch.testing.assert_close(table[i], m.table(extra).reshape(35, 4))
        torch.testing.assert_close(computed[i], m(states[i], extra[rows[i] % 5]))
        torch.testing.assert_close(read[i], m(states[i], extra[rows[i] % 5]))
    for m in mlps:  # unstack writes the (here changed) stacked weights back
        m.head.bias.data.zero_()
    stacked.unstack(mlps)
    for i, m in enumerate(mlps):
        assert torch.equal(m.first.weight, stacked.first_w[i].T) and torch.equal(m.head.bias, stacked.head_b[i])


def test_distinct_pairs_by_hand():
    rows = torch.tensor([[[5, 3, 5], [9, 9, 9]], [[7, 7, 2], [4, 6, 6]]])  # [S=2, N=2, K=3]
    skill = np.array([[True, False], [True, True]])  # seed 0's second walker ran mu
    pairs, counts, inverse = distinct_pairs(rows.numpy(), skill, num_rows=10)
    assert counts == [2, 4]
    assert pairs.tolist() == [[3, 5, 0, 0], [2, 4, 6, 7]]  # seed 0 padded with row 0
    assert inverse.tolist() == [[[1, 0, 1], [0, 0, 0]], [[3, 3, 0], [1, 2, 2]]]


@pytest.mark.parametrize("from_table", [False, True])
def test_mlp_rows_gradients_do_not_depend_on_the_padding(from_table):
    # the padding a seed gets is set by its batch-mates; 1000 rows, so that a product summed over all
    # M rows would block its sum by M
    n, E, S, m = 300, 8, 2, 1000
    mlps = [MLP(n, 30, 128, extra=2, generator=torch.Generator().manual_seed(s)) for s in range(S)]
    g = torch.Generator().manual_seed(0)
    extra = torch.randn(E, 2, generator=g)
    rows = torch.randint(0, n * E, (S, m), generator=g)
    d_out = torch.randn(S, m, 30, generator=g)
    grads, outs = [], []
    for pad in (0, 7, 300):
        stacked = StackedMLP(mlps)
        padded = torch.cat([rows, torch.zeros(S, pad, dtype=rows.dtype)], 1)
        table = (*stacked.activations(extra), padded) if from_table else None
        out = stacked.rows(padded // E, extra[padded % E], [m] * S, table)
        out.backward(torch.cat([d_out, torch.zeros(S, pad, 30)], 1))
        grads.append([p.grad for p in stacked.params()])
        outs.append(out[:, :m].detach())
    for other, out in zip(grads[1:], outs[1:]):
        assert torch.equal(out, outs[0])
        for a, b in zip(grads[0], other):
            assert torch.equal(a, b)
    for i, mlp in enumerate(mlps):  # and they are the gradients of each seed's own network
        mlp(rows[i] // E, extra[rows[i] % E]).backward(d_out[i])
        want = (mlp.first.weight.grad.T, mlp.first.bias.grad, mlp.second.weight.grad, mlp.second.bias.grad,
                mlp.head.weight.grad, mlp.head.bias.grad)
        for a, b in zip(grads[0], want):
            torch.testing.assert_close(a[i], b, rtol=1e-4, atol=1e-4)


def test_a_seed_trains_the_same_alone_and_with_other_seeds():
    # exact: every shape a seed's computation has is its own, padding adds exact zeros
    # (64 walkers: enough distinct (state, direction) pairs that a plain matrix product's sum over rows
    # would depend on the padding)
    alone = train_seeds([smoke(seed=1, num_walkers=64)], progress=False)[0]
    together = train_seeds([smoke(seed=s, num_walkers=64) for s in (4, 1, 2)], progress=False)[1]
    np.testing.assert_array_equal(alone["embedding"], together["embedding"])
    np.testing.assert_array_equal(alone["snapshots"], together["snapshots"])
    assert strip(alone["history"]) == strip(together["history"])
    for net in ("phi", "agent"):
        for k, v in alone["networks"][net].items():
            assert torch.equal(v, together["networks"][net][k]), k


def test_seeds_together_match_the_single_seed_trainer_over_a_short_run():
    # within float tolerance: the sums run in another order. phi's head bias has gradient 0 (eq. (6)
    # only sees differences of phi) up to rounding, which RMSprop's first steps amplify, so the
    # embeddings are compared up to a translation
    cfgs = [smoke(seed=s, num_updates=5) for s in (1, 2, 3)]
    for cfg, got in zip(cfgs, train_seeds(cfgs, progress=False)):
        want = train(cfg, progress=False)
        assert set(got) == set(want) and set(got["metrics"]) == set(want["metrics"])
        assert all(set(row) == HISTORY_KEYS for row in got["history"])
        centre = lambda e: e - e.mean(0)  # noqa: E731
        np.testing.assert_allclose(centre(got["embedding"]), centre(want["embedding"]), atol=1e-4)
        for a, b in zip(got["history"], want["history"]):
            assert (a["update"], a["reach"], a["coverage"]) == (b["update"], b["reach"], b["coverage"])  # same walks
            for k in ("loss_rep", "loss_boredom", "entropy_hi", "entropy_low"):
                assert a[k] == pytest.approx(b[k], rel=1e-4, abs=1e-6), k
            # a rank statistic: pairs of states whose embedding distances differ by less than the
            # rounding (~1e-6 here) swap ranks, and each swap moves it by ~1e-5
            assert a["dynamics_rank"] == pytest.approx(b["dynamics_rank"], abs=1e-3)


def test_a_seed_without_skills_takes_no_a2c_step():
    # p_rw = 1: every walker runs mu, so erl.train never steps the policies; nor may train_seeds
    cfg = smoke(p_rw=1.0)
    got = train_seeds([cfg, replace(cfg, seed=1)], progress=False)
    for g, seed in zip(got, (0, 1)):
        want = train(replace(cfg, seed=seed), progress=False)
        for k, v in want["networks"]["agent"].items():
            assert torch.equal(v, g["networks"]["agent"][k]), k
        assert np.isnan(g["history"][-1]["entropy_low"])


def test_restore_undoes_a_step_for_the_seeds_that_take_no_part():
    from erl_lite.seeds_together import restore

    w = torch.nn.Parameter(torch.ones(2, 3))
    opt = torch.optim.RMSprop([w], lr=0.1, foreach=True)
    for step in range(2):  # the second step: seed 1 had no skill walkers
        skip = [1] if step == 1 else []
        before = w.detach().clone(), {k: t.clone() for k, t in opt.state[w].items()}
        kept = [[(p, p.detach()[i].clone(), {k: t[i].clone() for k, t in opt.state[p].items() if t.dim()})
                 for p in opt.state] for i in skip]
        w.grad = torch.tensor([[1.0, -2.0, 3.0], [0.5, 0.5, 0.5]])
        opt.step()
        restore(kept, skip, opt)
    assert torch.equal(w[1], before[0][1]) and torch.equal(opt.state[w]["square_avg"][1], before[1]["square_avg"][1])
    assert not torch.equal(w[0], before[0][0])


def test_only_configs_that_differ_in_their_seed_train_together():
    with pytest.raises(ValueError, match="differ only in their seed"):
        train_seeds([smoke(), smoke(seed=1, lr=1e-2)], progress=False)
    with pytest.raises(ValueError, match="gridworld"):
        train_seeds([mujoco_preset("pointmaze", "smoke")], progress=False)


def test_the_cli_trains_seeds_together_into_one_directory_each(tmp_path, capsys):
    from erl_lite.__main__ import main
    from erl_lite.runs import RESULT_FILES, load_result

    out = tmp_path / "runs"
    assert main(["train", "--env", "umaze", "--budget", "smoke", "--seeds", "0,2", "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["seed-0", "seed-2"]
    for s in (0, 2):
        assert sorted(p.name for p in (out / f"seed-{s}").iterdir()) == sorted([*RESULT_FILES, "provenance.json"])
        result = load_result(out / f"seed-{s}")
        assert result["config"]["config"]["seed"] == s
    assert main(["train", "--env", "pointmaze", "--budget", "smoke", "--seeds", "0,1", "--out", str(tmp_path / "p")]) == 2
    assert "gridworld" in capsys.readouterr().err and not (tmp_path / "p").exists()


def test_rmsprop_takes_torchs_steps_bit_for_bit():
    from erl_lite.seeds_together import RMSprop

    g = torch.Generator().manual_seed(0)
    w0 = torch.randn(4, 50, 8, generator=g)
    ours, theirs = torch.nn.Parameter(w0.clone()), torch.nn.Parameter(w0.clone())
    opts = RMSprop([ours], lr=1e-3), torch.optim.RMSprop([theirs], lr=1e-3)
    for step in range(20):
        grad = torch.randn(4, 50, 8, generator=g) * 10.0 ** -(step % 8)
        grad[:, : 10 + step] = 0.0  # rows outside the batch: no gradient, average 0 or decaying
        grad[0, 40:] *= 1e-20  # averages below the clamp, down to zero
        for p, opt in zip((ours, theirs), opts):
            opt.zero_grad()
            p.grad = grad.clone()
            opt.step()
        assert torch.equal(ours, theirs)
        assert torch.equal(opts[0].state[ours]["square_avg"], opts[1].state[theirs]["square_avg"])


def test_a2c_terms_by_hand_are_autograds():
    from erl_lite.seeds_together import policy_terms, value_terms

    g = torch.Generator().manual_seed(0)
    S, M, A, X = 2, 5, 4, 30
    logits = torch.randn(S, M, A, generator=g, requires_grad=True)
    values = torch.randn(S, M, 3, generator=g, requires_grad=True)
    index, actions = torch.randint(0, M, (S, X), generator=g), torch.randint(0, A, (S, X), generator=g)
    col = torch.randint(0, 3, (S, X), generator=g)
    weight = (torch.rand(S, X, generator=g) < 0.7).float() / 20  # a mask over a count
    target, advantage = torch.randn(S, X, generator=g), torch.randn(S, X, generator=g)
    policy, ent, d_logits = policy_terms(logits.detach(), index, actions, weight, advantage, 0.3)
    v, term, d_values = value_terms(values.detach(), index, col, weight, target, 0.5)
    logp = torch.log_softmax(logits, -1)
    entropy = -(logp.exp() * logp).sum(-1)
    want_policy = -(weight * logp[torch.arange(S)[:, None], index, actions] * advantage).sum(1)
    want_ent = (weight * entropy[torch.arange(S)[:, None], index]).sum(1)
    want_v = values[torch.arange(S)[:, None], index, col]
    want_term = (weight * (target - want_v) ** 2).sum(1)
    (want_policy - 0.3 * want_ent + 0.5 * want_term).sum().backward()
    torch.testing.assert_close(policy, want_policy.detach())
    torch.testing.assert_close(ent, want_ent.detach())
    torch.testing.assert_close(v, want_v.detach())
    torch.testing.assert_close(term, want_term.detach())
    torch.testing.assert_close(d_logits, logits.grad)
    torch.testing.assert_close(d_values, values.grad)


def test_softmax_is_the_agents_bit_for_bit():
    from erl_lite.agent import softmax as agents
    from erl_lite.seeds_together import softmax

    rng = np.random.default_rng(0)
    for shape in ((3, 40, 4), (2, 30, 8), (5, 1)):
        logits = (rng.standard_normal(shape) * 5).astype(np.float32)
        np.testing.assert_array_equal(softmax(logits), agents(logits))
