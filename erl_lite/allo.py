"""ALLO, the augmented Lagrangian Laplacian objective (Gomez, Bowling & Machado, 2024), on gridworlds.

Lap-rep (:mod:`erl_lite.laprep`) learns *a* basis of the span of the d smallest
eigenvectors of the Laplacian: the graph-drawing objective is invariant to a
rotation of the features. ALLO learns the eigenvectors themselves, in order, and
their eigenvalues. Its objective (:func:`erl_lite.losses.allo_loss`) puts a
stop-gradient on the earlier feature of each orthonormality constraint, so that
u_j is made orthogonal to u_0..u_{j-1} and never the other way, and it is
optimised by gradient descent in the features and gradient ascent in the duals
beta; the paper proves that the one stable equilibrium is u_i = e_i with
``beta_ii = -2 lambda_i``. The barrier coefficient b grows slowly with the
squared constraint errors.

One update here (:class:`AlloObjective`, through the loop of Lap-rep,
:func:`erl_lite.laprep.fit_online`, on the same online random-walk data):

1. collect a batch of N K-step random walks from the prior into the buffer;
2. draw ``batch_size`` lagged pairs (u, v) and two batches of independent states
   (x, y) from the buffer (:func:`erl_lite.laprep.sample_pairs`);
3. one Adam step on the features at the rate ``s * lr``, the duals and b held fixed;
4. ``beta <- clip(beta + s * dual_lr * errors, +-max_dual)`` (lower-triangular), with
   errors the batch's ``<u_j, u_k> - delta_jk``;
5. ``b <- clip(b + s * barrier_rate * mean(max(q, 0)), 0, max_barrier)`` with q the
   moving average (rate ``quadratic_error_rate``) of the quadratic errors.

Steps 4 and 5 are those of the authors' code (``src/trainer/al.py`` of
tarod13/laplacian_dual_dynamics), on the scale of our objective (see
:func:`~erl_lite.losses.allo_loss`). ``s`` is 1 but over the last ``anneal`` of the
updates, where it falls linearly to 0 (:meth:`AlloObjective.step_scale`; ALLO keeps
its steps constant: a departure, below).

The network has d + 1 outputs: the first is meant to be the constant eigenvector
(eigenvalue 0), the next d the non-constant ones. The run's ``embedding`` is the
last d (the representation), [n_states, d].

What is measured (against :func:`erl_lite.metrics.laplacian_eigenvectors`):

* ``cosines`` [d]: :func:`erl_lite.metrics.eigenvector_cosines`, feature i against
  the i-th non-constant eigenvector (degenerate eigenvalues: see there), and their
  mean ``cosine``; ``cosines_strict`` without grouping the degenerate ones;
* ``eigenvalues`` [d + 1]: ``-beta_ii / 2``, against ``exact_eigenvalues`` [d + 1]:
  those of the Laplacian the lagged pairs define, ``L_w = I - sum_k w_k P^k``
  (the eigenvectors of ``I - P``, eigenvalues ``1 - sum_k w_k (1 - lambda)^k``,
  :func:`erl_lite.laprep.lag_weights`), which is what the graph term estimates;
  ``eigenvalue_error``: their mean relative error over the d non-constant ones;
* ``alignment`` (:func:`~erl_lite.metrics.subspace_alignment`) and ``dynamics_rank``,
  as for Lap-rep.

Why b = 0.5 and an annealed step (measured with d = 10 under the uniform prior,
6000 updates, seed 0; mean cosine over the ten eigenvectors, 4-rooms / U-maze / T-maze):
ALLO's own values (b = 2, constant step) 0.70 / 0.93 / 0.95, the T-maze's first two
at 0.92 and 0.91; b = 2 annealed 0.78 / 0.99 / 0.99; b = 0.5 constant
0.955 / 0.985 / 0.988; b = 0.5 annealed (ours) 0.981 / 0.996 / 0.997. As for Lap-rep's
beta, the barrier's minibatch-gradient noise grows with b while the pull that orders
the features is the eigen-gap, tiny in these mazes. With a constant step Adam keeps the
features jittering, and eigenvectors whose eigenvalues are close (4-rooms: lambda_8 and
lambda_9, 1.6 % apart) drift out of order again: the 4-rooms at b = 0.5, seeds 0-2,
reached 0.96-0.97 by 5000 updates and fell back to 0.77-0.92 at 10,000. The anneal
scales every step of the descent-ascent (Adam's rate, the duals' step, b's growth), so
that the duals do not walk on against frozen features.

The eigenvalues are what ALLO does not deliver here: the duals end 41-54 % off the exact
eigenvalues (d = 10, uniform prior, book budget, seed 0, the three mazes; on the U-maze after
the paper's 80,000 updates still 58 %), while the Rayleigh quotients of the learned features
(:meth:`AlloObjective.rayleigh_quotients`, ``rayleigh_error`` in the metrics) are within
0.2-0.8 %. Measured by ``benchmarks/allo_duals.py`` (``results/allo_duals``), two causes:

* The duals are slow. At a fixed point of the descent-ascent a feature's norm sits where
  ``2 lambda_i + beta_ii + 2 b err_ii = 0``, and the dual climbs by ``dual_lr * err_ii`` an update,
  so an offset of the dual decays with a time constant of ``2 b / dual_lr`` updates (10,000 at
  b = 0.5) if the features follow at once. Measured (U-maze, d = 2, b held at 0.5): 20,600;
  with dual_lr = 1e-3, 1,300 against 1,000. With d = 10 and b growing, 14,000-19,000: after
  6,000 updates the larger eigenvalues' duals are still climbing from 0 (the U-maze's tenth at
  0.105 of 0.213), and the smallest sit above theirs, where the first updates put them (every
  norm still far below 1, each diagonal error near -1, -beta_ii / 2 rises by about
  dual_lr / 2 an update).
* A bias that grows with b: with the fast dual step (1e-3) and b held fixed (U-maze, d = 2),
  the duals end 0.002 and 0.003 above the two eigenvalues (0.0027 and 0.0105) at b = 0.25,
  0.006 and 0.020 at 0.5, 0.020 and 0.057 at 1, 0.055 and 0.137 at 2, while the Rayleigh
  quotients stay within 2e-4 of them for b <= 1 (0.3-3.7 % relative).

A small b does not rescue the duals with d = 10: held at 0.25 or below, the features no longer
become the ten eigenvectors within the budget (mean cosine 0.30-0.80), and with b growing from
0.1 they do (0.98-1.00) but b grows to 1.0-1.1 and the duals stay 41-48 % off. At this budget
the barrier that orders the features is the one that keeps the duals off, so the book reads the
eigenvalues off the features.

    import erl_lite as erl
    from erl_lite.allo import train
    out = train(erl.allo_preset("umaze", prior="uniform", dim=10))
    out["metrics"]["cosines"]
"""
from __future__ import annotations

import numpy as np
import torch

from .config import AlloConfig
from .envs.gridworld import GridWorld
from .laprep import evaluate as laprep_evaluate
from .laprep import fit_online, lag_weights
from .losses import allo_loss
from .metrics import eigenvector_cosines, laplacian_eigenvectors
from .networks import one_torch_thread


def lagged_eigenvalues(eigenvalues: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``L_w = I - sum_k w_k P^k`` from those of ``L = I - P``.

    Args:
        eigenvalues: [m] lambda of ``I - P``.
        weights: [K] w_k of the lags k = 1..K (:func:`erl_lite.laprep.lag_weights`).
    Returns:
        [m] ``1 - sum_k w_k (1 - lambda)^k``.
    """
    k = np.arange(1, len(weights) + 1)
    return 1.0 - ((1.0 - np.asarray(eigenvalues, dtype=np.float64))[:, None] ** k * weights).sum(1)


class AlloObjective:
    """ALLO's loss and dual / barrier updates, for :func:`erl_lite.laprep.fit_online`.

    Holds beta [d+1, d+1] (lower-triangular, from 0), b (from ``cfg.barrier``) and the
    moving average of the quadratic errors; the ground truth of the maze is computed once.
    """

    name = "ALLO"
    postfix = {"cos": "cosine", "b": "barrier"}

    def __init__(self, cfg: AlloConfig, env: GridWorld):
        if cfg.dim > env.n_states - 1:
            raise ValueError(f"dim={cfg.dim} needs more than the {env.n_states} states of {cfg.env} "
                             f"(d + 1 eigenvectors, the constant one included)")
        self.cfg, self.env, self.num_outputs = cfg, env, cfg.dim + 1
        # every non-constant eigenpair, so that a degenerate eigenspace is never cut at d
        self.values, self.vectors = laplacian_eigenvectors(env, env.n_states - 1)
        weights = lag_weights(cfg.horizon, cfg.discount)
        self.lagged = lagged_eigenvalues(self.values, weights)  # [n_states - 1]: every non-constant one
        self.exact = np.concatenate([lagged_eigenvalues(np.zeros(1), weights), self.lagged[:cfg.dim]])  # [d+1]
        self.duals = torch.zeros(self.num_outputs, self.num_outputs)
        self.barrier = float(cfg.barrier)
        self.quadratic = None  # moving average of the quadratic errors, [d+1, d+1]
        self._errors = self._quadratic = None

    def loss(self, phi_u, phi_v, phi_x, phi_y) -> torch.Tensor:
        """:func:`~erl_lite.losses.allo_loss` at the current duals and b ([B, d+1] each)."""
        loss, self._errors, self._quadratic = allo_loss(phi_u, phi_v, phi_x, phi_y, self.duals, self.barrier)
        return loss

    def step_scale(self, update: int) -> float:
        """1, then falling linearly to 0 over the last ``cfg.anneal`` of the updates (1-based)."""
        cfg = self.cfg
        if cfg.anneal == 0:
            return 1.0
        return min(1.0, (cfg.num_updates - update + 1) / (cfg.anneal * cfg.num_updates))

    def step(self, scale: float) -> None:
        """After the features' step: gradient ascent in the duals, growth of b (steps times ``scale``)."""
        cfg = self.cfg
        self.duals = torch.tril(torch.clamp(self.duals + scale * cfg.dual_lr * self._errors,
                                            -cfg.max_dual, cfg.max_dual))
        if self.quadratic is None:
            self.quadratic = self._quadratic
        else:
            self.quadratic = self.quadratic + cfg.quadratic_error_rate * (self._quadratic - self.quadratic)
        growth = scale * cfg.barrier_rate * float(torch.clamp(self.quadratic, min=0.0).mean())
        self.barrier = min(max(self.barrier + growth, 0.0), cfg.max_barrier)

    def embedding(self, table: np.ndarray) -> np.ndarray:
        """The representation: the d non-constant features, [n_states, d] of [n_states, d+1]."""
        return table[:, 1:]

    def eigenvalues(self) -> np.ndarray:
        """ALLO's eigenvalue estimates ``-beta_ii / 2`` [d+1], the constant one's first."""
        return -0.5 * torch.diagonal(self.duals).numpy().astype(np.float64)

    def rayleigh_quotients(self, embedding: np.ndarray) -> np.ndarray:
        """``<f_i, L_w f_i> / <f_i, f_i>`` [d] of the features [n_states, d], with the exact ``L_w``.

        The eigenvalue each learned feature carries, whatever the duals say: ``L_w`` has the
        eigenvectors of ``I - P`` (orthonormal, the constant one with eigenvalue 0) and the
        eigenvalues :func:`lagged_eigenvalues`, so the quotient is ``sum_k mu_k c_k^2 / ||f||^2``
        with ``c_k`` the feature's coordinates in that basis.
        """
        f = np.asarray(embedding, dtype=np.float64)
        c = self.vectors.T @ f  # [n_states - 1, d]: the non-constant coordinates
        return (self.lagged[:, None] * c ** 2).sum(0) / np.maximum((f ** 2).sum(0), 1e-300)

    def evaluate(self, table: np.ndarray) -> dict:
        """Metrics of the full table [n_states, d+1] (see the module docstring)."""
        embedding = self.embedding(table)
        cosines = eigenvector_cosines(embedding, self.values, self.vectors)
        const = np.abs(table[:, 0].sum()) / (np.linalg.norm(table[:, 0]) * np.sqrt(len(table)) + 1e-30)
        estimate, true = self.eigenvalues(), self.exact[1:]
        return {"cosine": float(cosines.mean()), "cosines": cosines.tolist(),
                "cosine_constant": float(const),
                "eigenvalue_error": float(np.mean(np.abs(estimate[1:] - true) / true)),
                "rayleigh_error": float(np.mean(np.abs(self.rayleigh_quotients(embedding) - true) / true)),
                "barrier": self.barrier, **laprep_evaluate(embedding, self.env, self.vectors[:, :self.cfg.dim])}

    def final(self, table: np.ndarray) -> dict:
        """The end-of-run metrics beside :meth:`evaluate`'s: strict cosines and both eigenvalue lists."""
        strict = eigenvector_cosines(self.embedding(table), self.values, self.vectors, rtol=0.0)
        return {"cosines_strict": strict.tolist(), "eigenvalues": self.eigenvalues().tolist(),
                "rayleigh_eigenvalues": self.rayleigh_quotients(self.embedding(table)).tolist(),
                "exact_eigenvalues": self.exact.tolist(), "duals": self.duals.numpy().tolist()}


@one_torch_thread
def train(cfg: AlloConfig, progress: bool = True) -> dict:
    """Train ALLO online from random walks, the data of Lap-rep.

    Args:
        cfg: the run's :class:`~erl_lite.config.AlloConfig`.
        progress: show a tqdm progress bar.
    Returns:
        dict as :func:`erl_lite.laprep.train`'s: ``embedding`` float32 [n_states, d] (the d
        non-constant features); ``snapshot_updates`` int [S]; ``snapshots`` float32
        [S, n_states, d]; ``history`` (a row every ``log_every`` updates: update, env_steps,
        loss, cosine, cosines [d], cosine_constant, eigenvalue_error, barrier, alignment,
        dynamics_rank, wall_s); ``metrics`` (the last row's measures, and cosines_strict [d],
        eigenvalues [d+1], exact_eigenvalues [d+1], duals [d+1, d+1], loss, env_steps, wall_s,
        cpu_s).
    Raises:
        RuntimeError: if the loss stops being finite.
        ValueError: if the maze has fewer than d + 2 states.
    """
    return fit_online(cfg, AlloObjective, progress, f"allo {cfg.env} {cfg.prior} d={cfg.dim}")
