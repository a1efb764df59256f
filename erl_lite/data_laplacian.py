"""The Laplacian of a random-walk run's own data: the loss Lap-rep's minibatches estimate, and how close a run is.

Lap-rep (:mod:`erl_lite.laprep`) takes one Adam step per update on a minibatch
estimate of the graph-drawing objective (:func:`erl_lite.losses.laplacian_loss`).
In a gridworld the law of its data is known exactly, so the objective it is
minimising in expectation can be computed, and with it the exact minimum, whatever
the prior. That tells whether a run has converged *on its own data*: under the
non-uniform prior the features cannot be compared with the full maze's
eigenvectors (the data never reach the far end), but they can be compared with the
eigenvectors of the Laplacian of the data they were trained on.

The data law (:func:`pair_law`). Batch starts follow the prior's stationary law:
uniform (uniform prior), or ``pi = p e_s0 + (1 - p) pi P^K`` (non-uniform prior:
each walker sent back to s0 with probability p, else it goes on from where its
last K-step walk ended). The state t steps into a walk has the law ``pi_t = pi P^t``;
a pair (u, v) of :func:`erl_lite.laprep.sample_pairs` takes t uniform in 0..K-1 and a
lag k from the truncated geometric law with ``max_lag = K - t``, so its joint law is
``W_raw = sum_t sum_k p(k | K - t) / K diag(pi_t) P^k``; the independent states x, y
are uniform over a walk's K + 1 steps: ``rho = mean_t pi_t``.

The exact objective (:func:`objective`), with ``W`` the symmetrised pair law,
``L = diag(W 1) - W`` and ``R = diag(rho)``::

    E[laplacian_loss] = tr(F^T L F) + beta ||F^T R F - I||_F^2

Its minimum over the features F [n, d] (:func:`minimum`): with the generalised
eigenpairs ``L v = lambda R v`` (R-orthonormal, ascending; lambda_0 = 0 the
constant), F = [s_0 v_0, ..., s_{d-1} v_{d-1}] Q for any rotation Q, with
``s_j^2 = 1 - lambda_j / (2 beta)``, and the value ``sum_{j<d} lambda_j - lambda_j^2 / (4 beta)``.
A run's *excess* is ``(objective - minimum) / minimum``: 0 at convergence; mixing a
fraction ``sin^2(theta)`` of the next eigenvector into the last one costs about
``sin^2(theta) (lambda_d - lambda_{d-1}) / minimum`` of it.

This is the objective of the data's stationary law, the limit of a large buffer.
It is not what Lap-rep minimises. The orthonormality term is quadratic in the
state frequencies of the buffer the minibatch comes from, so a finite buffer adds,
in expectation, ``beta E||F^T (R_buf - R) F||^2`` (R_buf = diag of the buffer's own
state frequencies): a penalty on features that are large where the buffer's
frequencies fluctuate most, the rarely visited states. Under the non-uniform prior
it is decisive: at the stationary optimum of the U-maze (d = 2, 10 batches of 32
walks) it is 38 times the stationary minimum (uniform prior: 0.13 times).
:class:`BufferObjective` adds it, by Monte Carlo over independent buffers drawn from
the data's stationary law (:func:`buffer_frequencies`), and finds the minimum by
L-BFGS; its :meth:`~BufferObjective.span_excess` (the excess of the span of a run's
features, which is what an agent that standardises them sees) measures how far a run
is from convergence on its own data.

    import erl_lite as erl
    from erl_lite.data_laplacian import BufferObjective
    cfg = erl.laprep_preset("umaze", prior="nonuniform")
    own = BufferObjective(cfg, erl.GridWorld.from_name("umaze"))
    own.span_excess(features)  # features [n_states, d]: 0 at the span of a minimiser
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .envs.gridworld import GridWorld
from .envs.priors import make_prior
from .laprep import lag_law
from .metrics import random_walk_matrix

# States whose share of the data is below this fraction of the largest are left out of the
# generalised eigenproblem (their weight in the objective is nil; their features are untrained).
RHO_FLOOR = 1e-12


def start_law(env: GridWorld, prior: str, p_reset: float, horizon: int) -> np.ndarray:
    """The stationary law of the states a batch's walks start from: [n_states].

    Uniform prior: uniform. Non-uniform prior: ``pi = p e_s0 (I - (1 - p) P^K)^-1``.
    """
    n = env.n_states
    if prior == "uniform":
        return np.full(n, 1.0 / n)
    if prior != "nonuniform":
        raise ValueError(f"unknown prior {prior!r}; known priors: uniform, nonuniform")
    PK = np.linalg.matrix_power(random_walk_matrix(env), horizon)
    e0 = np.zeros(n)
    e0[env.start] = p_reset
    pi = np.linalg.solve((np.eye(n) - (1.0 - p_reset) * PK).T, e0)
    pi = np.clip(pi, 0.0, None)
    return pi / pi.sum()


def pair_law(env: GridWorld, prior: str, p_reset: float, horizon: int,
             discount: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact law of Lap-rep's training pairs under the prior's stationary data.

    Returns:
        W [n, n]: the symmetrised joint law of the lagged pairs (u, v) (sums to 1);
        rho [n]: the law of an independent state x (or y).
    """
    P = random_walk_matrix(env)
    K = horizon
    pis = np.empty((K + 1, env.n_states))
    pis[0] = start_law(env, prior, p_reset, K)
    for t in range(K):
        pis[t + 1] = pis[t] @ P
    # a[k-1] = sum over t with K - t >= k of p(k | K - t) / K * pi_t
    a = np.zeros((K, env.n_states))
    for t in range(K):
        a[:K - t] += lag_law(K - t, discount)[:, None] / K * pis[t]
    W = np.zeros((env.n_states, env.n_states))
    Pk = np.eye(env.n_states)
    for k in range(1, K + 1):
        Pk = Pk @ P
        W += a[k - 1][:, None] * Pk
    W = 0.5 * (W + W.T)
    return W, pis.mean(0)


@dataclass(frozen=True)
class DataLaplacian:
    """The Laplacian of a run's data and the exact graph-drawing objective on it.

    Attributes:
        L: [n, n] ``diag(W 1) - W`` of the symmetrised pair law W.
        rho: [n] the law of the independent states.
        beta: the objective's orthonormality weight.
        values: [m] generalised eigenvalues of ``L v = lambda R v``, ascending (m states with data).
        vectors: [n, m] their eigenvectors, R-orthonormal (zero on states without data).
    """

    L: np.ndarray
    rho: np.ndarray
    beta: float
    values: np.ndarray
    vectors: np.ndarray

    @classmethod
    def from_law(cls, W: np.ndarray, rho: np.ndarray, beta: float) -> "DataLaplacian":
        """From a pair law W [n, n] (symmetric) and a state law rho [n]."""
        L = np.diag(W.sum(1)) - W
        keep = rho > RHO_FLOOR * rho.max()
        r = np.sqrt(rho[keep])
        values, u = np.linalg.eigh(L[np.ix_(keep, keep)] / r[:, None] / r[None, :])
        vectors = np.zeros((len(rho), len(values)))
        vectors[keep] = u / r[:, None]
        return cls(L, rho, float(beta), np.clip(values, 0.0, None), vectors)

    @classmethod
    def of(cls, cfg, env: GridWorld) -> "DataLaplacian":
        """The data of a :class:`~erl_lite.config.LapRepConfig` run in ``env``."""
        W, rho = pair_law(env, cfg.prior, cfg.p_reset, cfg.horizon, cfg.discount)
        return cls.from_law(W, rho, cfg.beta)

    def objective(self, features: np.ndarray) -> float:
        """``tr(F^T L F) + beta ||F^T R F - I||^2``: the expected Lap-rep loss of F [n, d]."""
        F = np.asarray(features, dtype=np.float64)
        gram = F.T @ (self.rho[:, None] * F)
        return float(np.einsum("nd,nd->", F, self.L @ F)
                     + self.beta * ((gram - np.eye(F.shape[1])) ** 2).sum())

    def optimum(self, dim: int) -> np.ndarray:
        """A minimiser [n, dim]: ``s_j v_j`` with ``s_j^2 = 1 - lambda_j / (2 beta)`` (any rotation also is)."""
        lam = self.values[:dim]
        return self.vectors[:, :dim] * np.sqrt(np.clip(1.0 - lam / (2 * self.beta), 0.0, None))

    def minimum(self, dim: int) -> float:
        """The objective's minimum over [n, dim] features: ``sum_{j<d} lambda_j - lambda_j^2 / (4 beta)``
        (lambda_j capped at 2 beta, where the feature is better 0)."""
        lam = np.minimum(self.values[:dim], 2 * self.beta)
        return float((lam - lam ** 2 / (4 * self.beta)).sum())

    def excess(self, features: np.ndarray) -> float:
        """``(objective(F) - minimum) / minimum``: 0 when F [n, d] is a minimiser."""
        low = self.minimum(np.shape(features)[1])
        return (self.objective(features) - low) / low

    def _weighted(self, features: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """sqrt(R) F_c and sqrt(R) [v_1..v_{dim-1}] (orthonormal): F_c centred with the weights rho."""
        F = np.asarray(features, dtype=np.float64)
        F = F - self.rho @ F
        r = np.sqrt(self.rho)[:, None]
        return r * F, r * self.vectors[:, 1:dim]

    def energy(self, features: np.ndarray) -> float:
        """Fraction of the rho-weighted energy of the centred F [n, d] in span(v_1..v_{d-1}).

        Wu et al.'s objective gives one feature to the constant, so d features carry the
        d - 1 smallest non-constant eigenvectors of the data's Laplacian at convergence.
        """
        X, V = self._weighted(features, np.shape(features)[1])
        total = (X ** 2).sum()
        return float(((V.T @ X) ** 2).sum() / total) if total > 0 else 0.0

    def balance(self, features: np.ndarray) -> float:
        """sigma_min / sigma_max of ``V^T sqrt(R) F_c`` (as :func:`erl_lite.metrics.span_balance`, rho-weighted)."""
        d = np.shape(features)[1]
        X, V = self._weighted(features, d)
        sv = np.linalg.svd(V.T @ X, compute_uv=False)
        return float(sv[-1] / sv[0]) if len(sv) == d - 1 and sv[0] > 0 else 0.0


CONVERGENCE_WINDOW = 4000  # updates the span excess is given to fall (converged_at)
CONVERGENCE_TOL = 0.05  # the relative fall over that window that still counts as falling


def converged_at(updates, excess, window: int = CONVERGENCE_WINDOW,
                 tol: float = CONVERGENCE_TOL) -> int | None:
    """A stopping rule on a run's span excess: the first update from which ``window`` more updates
    lower it by less than the fraction ``tol``.

    The first snapshot u at which the lowest excess over ``(u, u + window]`` is at least
    ``(1 - tol)`` times the lowest up to u (the lowest so far, since Adam's constant step keeps the
    features jittering about their optimum).

    Args:
        updates: [S] increasing update counts of the snapshots; excess: [S] their span excess.
        window: updates the excess is given to fall; tol: the relative fall that counts.
    Returns:
        that update, or None if no snapshot with a full window after it qualifies.
    """
    u, e = np.asarray(updates), np.asarray(excess, dtype=float)
    lowest = np.minimum.accumulate(e)  # the lowest up to each snapshot
    for i in np.flatnonzero(u + window <= u[-1]):  # snapshots with a full window after them
        if e[(u > u[i]) & (u <= u[i] + window)].min() >= (1.0 - tol) * lowest[i]:
            return int(u[i])
    return None


# A run within this span excess of its own data's optimum counts as converged (settled_at): its loss
# is within 5 % of the lowest its features' span allows once mixed and rescaled.
EXCESS_TOL = 0.05


def settled_at(updates, excess, tol: float = EXCESS_TOL) -> int | None:
    """A tolerance test on a run's record of its span excess: the first update from which every
    later snapshot is within ``tol``.

    Unlike :func:`converged_at` it asks how far the features are from what the exact objective's
    minimiser spans, not whether they are still moving, so a run that pauses on a plateau above
    ``tol`` has not settled. It reads the whole record (every later snapshot), so it says when a
    stored run settled, not when to stop one.

    Args:
        updates: [S] increasing update counts of the snapshots; excess: [S] their span excess.
        tol: the span excess below which a run counts as converged.
    Returns:
        that update, or None if the last snapshot is above ``tol``.
    """
    u, e = np.asarray(updates), np.asarray(excess, dtype=float)
    above = np.flatnonzero(e > tol)
    if len(above) == 0:
        return int(u[0])
    return None if above[-1] == len(e) - 1 else int(u[above[-1] + 1])


def buffer_frequencies(env: GridWorld, cfg, num_buffers: int, seed: int) -> np.ndarray:
    """State frequencies of independent replay buffers from the data's stationary law: [S, n_states].

    Each buffer holds ``cfg.buffer_batches`` consecutive batches of ``cfg.num_walkers``
    walks of K steps, as :class:`erl_lite.laprep.RandomWalkData` collects them: the first
    batch starts from :func:`start_law`, the next ones as the prior's ``next_batch`` gives
    them (non-uniform prior: each walker sent back to s0 with probability p, else where its
    walk ended; uniform prior: afresh); every one of a walk's K + 1 states counts, as ``sample_pairs``
    draws them.
    """
    rng = np.random.default_rng(seed)
    n, walkers = env.n_states, num_buffers * cfg.num_walkers
    prior = make_prior(cfg.prior, env, walkers, cfg.p_reset)  # every buffer's walkers side by side
    states = rng.choice(n, size=walkers, p=start_law(env, cfg.prior, cfg.p_reset, cfg.horizon))
    owner = np.repeat(np.arange(num_buffers), cfg.num_walkers)[:, None] * n
    counts = np.zeros(num_buffers * n)
    for batch in range(cfg.buffer_batches):
        if batch:
            states = prior.next_batch(states, rng)
        walks = env.random_walk(states, cfg.horizon, rng)  # [S N, K+1]
        states = walks[:, -1]
        counts += np.bincount((owner + walks).ravel(), minlength=num_buffers * n)
    counts = counts.reshape(num_buffers, n)
    return counts / counts.sum(1, keepdims=True)


def _lbfgs(x0: np.ndarray, value_and_grad, iterations: int) -> np.ndarray:
    """Minimise ``value_and_grad(x) -> (value, grad)`` from x0 with torch's L-BFGS: the argmin."""
    import torch
    x = torch.tensor(x0, dtype=torch.float64, requires_grad=True)
    opt = torch.optim.LBFGS([x], max_iter=iterations, tolerance_grad=1e-12, tolerance_change=1e-15,
                            history_size=20, line_search_fn="strong_wolfe")

    def closure():
        value, grad = value_and_grad(x.detach().numpy())
        x.grad = torch.from_numpy(np.asarray(grad, dtype=np.float64))
        return torch.tensor(value)

    opt.step(closure)
    return x.detach().numpy().copy()


class BufferObjective:
    """Lap-rep's expected minibatch loss with its finite buffer, and its minimum.

    ``objective(F) = tr(F^T L F) + beta mean_s ||F^T R_s F - I||^2`` with L of the
    stationary pair law (the attractive term is linear in the pair law, so a finite
    buffer adds nothing to it) and R_s the state frequencies of ``num_buffers``
    simulated buffers (:func:`buffer_frequencies`; a fixed seed, so the objective is a
    deterministic function of F). Its minimum moves by about 1 % between two sets of
    400 buffers (U-maze, non-uniform prior, d = 2).

    Args:
        cfg: a :class:`~erl_lite.config.LapRepConfig` (its data fields and beta).
        env: the maze.
    """

    def __init__(self, cfg, env: GridWorld, num_buffers: int = 400, seed: int = 0):
        self.stationary = DataLaplacian.of(cfg, env)
        self.L, self.beta = self.stationary.L, self.stationary.beta
        self.frequencies = buffer_frequencies(env, cfg, num_buffers, seed)  # [S, n]
        self._minima: dict[int, tuple[float, np.ndarray]] = {}

    def value_and_grad(self, features: np.ndarray) -> tuple[float, np.ndarray]:
        """The objective at F [n, d] and its gradient [n, d]."""
        F = np.asarray(features, dtype=np.float64)
        RF = self.frequencies[:, :, None] * F[None]  # [S, n, d]
        G = np.einsum("snd,ne->sde", RF, F) - np.eye(F.shape[1])  # [S, d, d]
        LF = self.L @ F
        value = np.einsum("nd,nd->", F, LF) + self.beta * (G ** 2).sum((1, 2)).mean()
        grad = 2 * LF + 4 * self.beta * np.einsum("snd,sde->ne", RF, G) / len(G)
        return float(value), grad

    def objective(self, features: np.ndarray) -> float:
        """The expected minibatch loss of F [n, d] (see the class docstring)."""
        return self.value_and_grad(features)[0]

    def minimise(self, dim: int, basis: int = 64, iterations: int = 3000) -> tuple[float, np.ndarray]:
        """(minimum, a minimiser [n, dim]) by L-BFGS, cached per dim.

        The search runs in the span of the ``basis`` smoothest stationary eigenvectors
        (F = V C, C [basis, dim]; ``V^T L V`` is diagonal and ``V^T R_s V`` is computed once),
        from the stationary optimum: on the U-maze (non-uniform prior, d = 2) it found a
        lower minimum than a search over all 270 states, in a tenth of the time.
        """
        if dim not in self._minima:
            st = self.stationary
            m = min(basis, st.vectors.shape[1])
            V, lam = st.vectors[:, :m], st.values[:m]
            M = np.einsum("nm,sn,nk->smk", V, self.frequencies, V)  # [S, m, m]

            def value_and_grad(c):
                MC = np.einsum("smk,kd->smd", M, c)
                G = np.einsum("md,sme->sde", c, MC) - np.eye(dim)  # [S, d, d]
                value = (lam[:, None] * c ** 2).sum() + self.beta * (G ** 2).sum((1, 2)).mean()
                return value, 2 * lam[:, None] * c + 4 * self.beta * np.einsum("smd,sde->me", MC, G) / len(G)

            c0 = np.sqrt(np.clip(1 - lam[:dim] / (2 * self.beta), 0, None)) * np.eye(m)[:, :dim]
            best = V @ _lbfgs(c0, value_and_grad, iterations)
            self._minima[dim] = (self.objective(best), best)
        return self._minima[dim]

    def minimum(self, dim: int) -> float:
        """The smallest expected minibatch loss over [n, dim] features (numerical)."""
        return self.minimise(dim)[0]

    def excess(self, features: np.ndarray) -> float:
        """``(objective(F) - minimum) / minimum`` for F [n, d]: about 0 at convergence."""
        low = self.minimum(np.shape(features)[1])
        return (self.objective(features) - low) / low

    def span_excess(self, features: np.ndarray) -> float:
        """:meth:`excess` of ``F A`` at the best invertible A [d, d]: the excess of F's span.

        An agent that standardises each feature (:func:`erl_lite.evaluate.protocol.normalize`)
        and a linear critic see only the span of [F, 1], so the features' own scales (which
        Adam's constant step keeps jittering about their optimum) are taken out: this is 0
        exactly when span(F) is the span of a minimiser.
        """
        F = np.asarray(features, dtype=np.float64)

        def value_and_grad(a):
            value, grad = self.value_and_grad(F @ a)
            return value, F.T @ grad

        return self.excess(F @ _lbfgs(np.eye(F.shape[1]), value_and_grad, 500))
