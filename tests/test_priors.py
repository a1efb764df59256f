import numpy as np
import pytest

from erl_lite import GridWorld, NonUniformPrior, UniformPrior, make_prior


@pytest.fixture
def env():
    return GridWorld.from_name("umaze")


def away_from_s0(env, n, rng):
    """[n] random states, none of them s0, so that a reset is visible."""
    others = np.setdiff1d(np.arange(env.n_states), [env.start])
    return rng.choice(others, size=n)


def binomial_bound(n, p, sigmas=5.0):
    """Half-width of a ``sigmas``-standard-deviation band around the mean n p of Binomial(n, p)."""
    return sigmas * np.sqrt(n * p * (1 - p))


def test_nonuniform_reset_is_s0_for_every_walker(env):
    starts = NonUniformPrior(env, 64, p_reset=0.3).reset(np.random.default_rng(0))
    assert starts.shape == (64,) and starts.dtype == np.int64 and (starts == env.start).all()


@pytest.mark.parametrize("p_reset", [0.05, 0.3, 0.9])
def test_nonuniform_reset_frequency_is_p_reset(env, p_reset):
    n = 20000
    rng = np.random.default_rng(1)
    nxt = NonUniformPrior(env, n, p_reset).next_batch(away_from_s0(env, n, rng), rng)
    resets = int((nxt == env.start).sum())
    assert abs(resets - n * p_reset) < binomial_bound(n, p_reset)


def test_walkers_not_reset_keep_their_own_state(env):
    n = 5000
    rng = np.random.default_rng(2)
    states = away_from_s0(env, n, rng)
    before = states.copy()
    nxt = NonUniformPrior(env, n, 0.5).next_batch(states, rng)
    kept = nxt != env.start
    assert 0 < kept.sum() < n
    np.testing.assert_array_equal(nxt[kept], before[kept])  # each walker its own state, in place
    np.testing.assert_array_equal(states, before)  # the caller's array is not modified


def test_p_reset_one_sends_everyone_back(env):
    rng = np.random.default_rng(3)
    nxt = NonUniformPrior(env, 100, 1.0).next_batch(away_from_s0(env, 100, rng), rng)
    assert (nxt == env.start).all()


def test_resets_are_independent_across_batches(env):
    # a walker is never reset in k batches with probability (1 - p)^k
    n, p, k = 20000, 0.3, 3
    rng = np.random.default_rng(4)
    prior = NonUniformPrior(env, n, p)
    states = away_from_s0(env, n, rng)
    never = np.ones(n, bool)
    for _ in range(k):
        states = prior.next_batch(states, rng)
        never &= states != env.start
    q = (1 - p) ** k
    assert abs(never.sum() - n * q) < binomial_bound(n, q)


def test_uniform_is_uniform_by_chi_square(env):
    # Pearson's statistic of a multinomial sample: mean df = n_states - 1, variance 2 df.
    # Both tails: too uniform (e.g. cycling through the states) fails as well as too lumpy.
    n = 100000
    counts = np.bincount(UniformPrior(env, n).reset(np.random.default_rng(5)), minlength=env.n_states)
    assert counts.size == env.n_states and counts.sum() == n
    expected = n / env.n_states
    chi2 = ((counts - expected) ** 2 / expected).sum()
    df = env.n_states - 1
    assert abs(chi2 - df) < 5 * np.sqrt(2 * df)


def test_uniform_next_batch_ignores_where_the_walkers_were(env):
    prior = UniformPrior(env, 50)
    a = prior.next_batch(np.full(50, env.start), np.random.default_rng(6))
    b = prior.next_batch(np.arange(50), np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert ((0 <= a) & (a < env.n_states)).all()


def test_same_seed_same_starts(env):
    p = make_prior("nonuniform", env, 32, 0.5)
    s = np.arange(32)
    a = p.next_batch(s, np.random.default_rng(5))
    b = p.next_batch(s, np.random.default_rng(5))
    assert (a == b).all()


@pytest.mark.parametrize("kwargs, message", [
    (dict(name="teleport"), "unknown prior"),
    (dict(name="nonuniform", p_reset=-0.1), "p_reset"),
    (dict(name="nonuniform", p_reset=0.0), "p_reset"),
    (dict(name="uniform", num_walkers=0), "num_walkers"),
])
def test_bad_priors(env, kwargs, message):
    args = dict(num_walkers=8, p_reset=0.3)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        make_prior(args.pop("name"), env, **args)
