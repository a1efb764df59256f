"""Seeds trained together: Algorithm 1 for S gridworld runs that differ only in their seed, as one computation.

:func:`train_seeds` runs the loop of :func:`erl_lite.erl.train` once for S seeds:

* every network of every seed is one :class:`StackedMLP`, its weights stacked on a
  leading seed axis, so that one batched matrix product (``torch.baddbmm``) serves
  every seed; one RMSprop step updates every seed's weights (RMSprop is elementwise,
  so each seed's slice moves as its own optimiser would move it);
* the S x N walkers step through one loop of :func:`collect_together` (each seed's
  transition table and policy tables offset into one big table);
* every random number is drawn from the seed's own ``np.random.Generator`` and
  ``torch.Generator``, in the order :func:`erl_lite.erl.train` draws it: the initial
  weights, the prior, ``is_rw``, the collector's uniforms, the (x, y) permutation.
  The walkers of a seed therefore take the same steps as in :func:`erl.train` as long
  as the networks agree.

A seed's result does not depend on the seeds that share its batch: bit for bit
(``tests/test_seeds_together.py``), because nothing a seed computes takes its shape or its
order of summation from the others. The phi, pi_hi and pi_low networks run on their whole
table (every state, and every (state, direction) pair for pi_low) once per update, without
grad for the policies: the collector samples from those tables, and the A2C step reads
pi_hi's and pi_low's outputs at the batch's inputs from them (:meth:`StackedMLP.activations`)
instead of computing them again. V_hi and V_low run on the seed's own distinct inputs of the
batch (the skill starts; the (state, direction) pairs, as :meth:`HierarchicalAgent.low_terms`
does), padded at the end to the longest seed's count. The A2C losses are masked means over
all N walkers of the seed (the random walkers masked out), their gradients written by hand
(:func:`policy_terms`, :func:`value_terms`) and taken back through each network on the seed's
distinct rows by :func:`rows_backward`, whose every sum over rows is one product of the
seed's own size (:func:`seed_sums`: padding adds nothing, where a batched product over all
rows would block its sum by their number). phi's step goes through autograd (eq. (4) masks
the skill walkers out, the boredom term the random walkers).

Against :func:`erl.train` the agreement is to float rounding, not bit for bit: the same
sums run in another order (over the full table and all N walkers, where erl.train sums
over the selected rows and walkers). Two effects make the runs part: phi's output bias has
gradient 0 in exact arithmetic (eq. (6) sees differences of phi only), so its computed
gradient is rounding, which RMSprop's first steps scale up to ~1e-3 (the embeddings agree
up to a translation); and once the rounding has grown enough that a uniform falls between
the two runs' cumulative probabilities, a walker takes another step and the two runs become
different samples of the same training (U-maze, book settings: seed 0 after 9 updates,
seed 1 after 31, seed 2 after 40). At 4000 updates (U-maze, seeds 0-2; the book budget then) both
trainers end at dynamics rank 0.999 on every seed and meet chapter 6's Figure 3 targets
(``benchmarks/seeds_together.py --compare``), but their embeddings differ as two seeds'
would. The run store trains every gridworld ERL run with this module
(:func:`erl_lite.experiments.get_runs`: the seeds of one config together; one seed alone through
:func:`train_seeds` too), so a stored run does not depend on which call trained it.

Cost (``benchmarks/seeds_together.py --updates 200 --seeds 1,3 --rounds 3``, one process, the
other core busy with a niced job, ``results/scaling/seeds_together.json``): per seed, an update
with 3 seeds together costs 0.49 of a single-seed update (19.3 against 39.1 ms), one seed alone
0.74. The ratio moves with the machine: four earlier runs of the same hour gave 0.55-0.62
(17.4-22.5 ms against 28.8-40.7 ms). Since the single-seed trainer's tanh saves its output in
``forward`` (it runs through autograd; this module has its own backward), a run by the same script
gave 0.62 (18.35 against 29.60 ms), one seed alone 1.02. In a book build, with two worker processes sharing the
machine, a 3-seed group costs about what a 2-seed group does per seed. What is left is per-seed
work that batching cannot share: at 3 seeds the policy and phi tables (12.9 ms; every state x
|Omega| rows through a 128-wide MLP for pi_low), the four policy networks' backward on the batch's
rows (13.0 ms), the A2C loss (8.8 ms) and phi's step (7.5 ms) of a 58 ms update; the rest is the
collector's numpy loop and a few hundred small tensor operations.

Gridworld configs (:class:`~erl_lite.config.ERLConfig`) only; the MuJoCo mazes step
bodies through a physics engine and train one seed at a time.
"""
from __future__ import annotations

import time

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from .agent import mc_returns
from .config import ERLConfig, identity, replace
from .domains import Batch, GridDomain
from .erl import PhaseClock, snapshot_points
from .networks import MLP, one_torch_thread, tanh, tanh_


def seed_sums(dy: torch.Tensor, x: torch.Tensor | None, counts: list[int]) -> tuple[torch.Tensor | None, torch.Tensor]:
    """Each seed's sums over its own rows: ``dy[i, :m_i]^T x[i, :m_i]`` and ``dy[i, :m_i].sum(0)``.

    One product per seed of the seed's own size, so that the padding its batch-mates set adds
    nothing to its sum (a batched product over all M rows blocks its sum by M, which would move
    the rounding).

    Args:
        dy: [S, M, o]; x: [S, M, i] or None; counts: [S] rows of each seed that are not padding.
    Returns:
        ([S, o, i] or None, [S, o]).
    """
    S, _, o = dy.shape
    dw = None if x is None else dy.new_empty((S, o, x.shape[-1]))
    db = dy.new_empty((S, o))
    for i, m in enumerate(counts):
        if x is not None:
            torch.mm(dy[i, :m].T, x[i, :m], out=dw[i])
        torch.sum(dy[i, :m], 0, out=db[i])
    return dw, db


def rows_forward(params: tuple, states: torch.Tensor, extra: torch.Tensor | None,
                 table: tuple | None = None) -> tuple[torch.Tensor, tuple]:
    """:class:`StackedMLP` on each seed's rows ``states`` [S, M] (and ``extra`` [S, M, x]), without grad.

    Without ``table`` the rows go through the network; with ``table = (a1, a2, out, rows)``
    (:meth:`StackedMLP.activations` at the same weights, and [S, M] rows of it) they are read from it.
    Returns ([S, M, out], what :func:`rows_backward` needs).
    """
    first_w, first_b, second_w, second_b, head_w, head_b = params
    S, M = states.shape
    n, H = first_w.shape[1] - (0 if extra is None else extra.shape[-1]), first_w.shape[-1]
    flat = (states + (torch.arange(S) * first_w.shape[1])[:, None]).reshape(-1)  # rows of the flattened first_w
    if table is not None:
        t1, t2, t_out, rows = table
        return take(t_out, rows), (params, flat, extra, (t1, t2, rows))
    h = first_w.reshape(-1, H).index_select(0, flat).view(S, M, H)
    if extra is not None:
        h = h + torch.baddbmm(first_b[:, None, :], extra, first_w[:, n:])
    else:
        h = h + first_b[:, None, :]
    a1 = tanh(h)
    a2 = tanh(torch.baddbmm(second_b[:, None, :], a1, second_w.transpose(1, 2)))
    return torch.baddbmm(head_b[:, None, :], a2, head_w.transpose(1, 2)), (params, flat, extra, (a1, a2))


def rows_backward(saved: tuple, d_out: torch.Tensor, counts: list[int]) -> tuple[torch.Tensor, ...]:
    """The gradients of the six stacked parameters from ``d_out`` [S, M, out] at the rows of :func:`rows_forward`.

    The backward autograd would take through the forward, but every sum over rows is the seed's
    own (:func:`seed_sums`): seed i's rows past ``counts[i]`` (padding, zero ``d_out``) add nothing.
    """
    (first_w, _, second_w, _, head_w, _), flat, extra, acts = saved
    if len(acts) == 3:
        t1, t2, rows = acts
        a1, a2 = take(t1, rows), take(t2, rows)  # [S, M, H]
    else:
        a1, a2 = acts
    S, R, H = first_w.shape
    d_head_w, d_head_b = seed_sums(d_out, a2, counts)
    d2 = torch.ops.aten.tanh_backward(torch.bmm(d_out, head_w), a2)
    d_second_w, d_second_b = seed_sums(d2, a1, counts)
    d1 = torch.ops.aten.tanh_backward(torch.bmm(d2, second_w), a1)
    _, d_first_b = seed_sums(d1, None, counts)
    d_first_w = d1.new_zeros((S * R, H)).index_add_(0, flat, d1.reshape(-1, H)).view(S, R, H)
    if extra is not None:
        x = extra.shape[-1]
        for i, m in enumerate(counts):  # the extra inputs' rows of first_w: [x, H] per seed
            torch.mm(extra[i, :m].T, d1[i, :m], out=d_first_w[i, R - x:])
    return d_first_w, d_first_b, d_second_w, d_second_b, d_head_w, d_head_b


class MLPRows(torch.autograd.Function):
    """:class:`StackedMLP` on each seed's own rows, padded, with gradients that do not depend on the padding.

    ``forward(first_w, first_b, second_w, second_b, head_w, head_b, states [S, M], extra [S, M, x] or None,
    counts [S], table) -> [S, M, out]``: :func:`rows_forward` and :func:`rows_backward` as an autograd
    function. Seed i's rows are its first ``counts[i]``, then padding (any state; its output gradient is zero).
    """

    @staticmethod
    def forward(ctx, first_w, first_b, second_w, second_b, head_w, head_b, states, extra, counts, table):
        out, ctx.saved = rows_forward((first_w, first_b, second_w, second_b, head_w, head_b), states, extra, table)
        ctx.counts = counts
        return out

    @staticmethod
    def backward(ctx, d_out):
        return (*rows_backward(ctx.saved, d_out, ctx.counts), None, None, None, None)


def policy_terms(logits: torch.Tensor, index: torch.Tensor, actions: torch.Tensor, weight: torch.Tensor,
                 advantage: torch.Tensor, entropy_coef: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """A2C's policy and entropy terms on X decisions per seed, and their gradient, by hand (no autograd).

    ``-sum_x w_x log pi(a_x | row_x) A_x - entropy_coef * sum_x w_x H(pi(. | row_x))``, the
    rows' logits [S, M, A] computed once per distinct input. The gradient by the logits is
    ``g - p sum_a g`` for ``g`` the summed ``-w A`` of each (row, action), plus
    ``entropy_coef W p (log p + H)`` for ``W`` the summed ``w`` of each row (dH/dz = -p (log p + H)).

    Args:
        logits: [S, M, A]; index: [S, X] long rows of the decisions; actions: [S, X] long;
        weight: [S, X] (mask / count: a masked mean); advantage: [S, X], no grad.
    Returns:
        (policy term [S], mean entropy [S], d loss / d logits [S, M, A]).
    """
    S, M, A = logits.shape
    logp = torch.log_softmax(logits, -1)
    p = logp.exp()
    entropy = -(p * logp).sum(-1)  # [S, M]
    rows = (index + (torch.arange(S) * M)[:, None]).reshape(-1)  # [S * X] rows of the flattened table
    entries = rows * A + actions.reshape(-1)
    wa = (weight * advantage).reshape(-1)
    policy = -(logp.reshape(-1).index_select(0, entries) * wa).view(S, -1).sum(1)
    ent = (entropy.reshape(-1).index_select(0, rows) * weight.reshape(-1)).view(S, -1).sum(1)
    g = logp.new_zeros(S * M * A).index_add_(0, entries, -wa).view(S, M, A)
    w_row = logp.new_zeros(S * M).index_add_(0, rows, weight.reshape(-1)).view(S, M, 1)
    d = g - p * g.sum(-1, keepdim=True) + entropy_coef * w_row * p * (logp + entropy[..., None])
    return policy, ent, d


def value_terms(values: torch.Tensor, index: torch.Tensor, col: torch.Tensor, weight: torch.Tensor,
                target: torch.Tensor, value_coef: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """A2C's baseline term ``sum_x w_x (G_x - V(row_x)[col_x])^2`` on X decisions per seed, and its gradient by hand.

    Args:
        values: [S, M, C] V at each distinct row; index, col: [S, X] long; weight, target: [S, X].
    Returns:
        (V at the decisions [S, X], the term [S], value_coef * d term / d values [S, M, C]).
    """
    S, M, C = values.shape
    entries = ((index + (torch.arange(S) * M)[:, None]) * C + col).reshape(-1)
    v = values.reshape(-1).index_select(0, entries).view(S, -1)
    err = target - v
    term = (weight * err * err).sum(1)
    d = values.new_zeros(S * M * C).index_add_(0, entries, (-2.0 * value_coef * weight * err).reshape(-1))
    return v, term, d.view(S, M, C)


class StackedMLP(nn.Module):
    """S copies of :class:`~erl_lite.networks.MLP` (one per seed), weights stacked on a leading seed axis.

    The parameters are the MLPs' parameters stacked, the first layer's transposed so that a
    state's row is contiguous: ``first_w`` [S, n_states + extra, H] (``MLP.first.weight.T``),
    ``first_b`` [S, H], ``second_w`` [S, H, H], ``second_b`` [S, H], ``head_w`` [S, out, H],
    ``head_b`` [S, out]. :meth:`unstack` copies them back into the per-seed modules.

    Args:
        mlps: the S networks (the same sizes), each initialised from its own seed's generator.
    """

    NAMES = (("first", "weight"), ("first", "bias"), ("second", "weight"), ("second", "bias"),
             ("head", "weight"), ("head", "bias"))

    def __init__(self, mlps: list[MLP]):
        super().__init__()
        self.n_states, self.extra = mlps[0].n_states, mlps[0].extra
        for layer, kind in self.NAMES:
            stacked = torch.stack([getattr(getattr(m, layer), kind).detach() for m in mlps])
            if (layer, kind) == ("first", "weight"):
                stacked = stacked.transpose(1, 2).contiguous()
            self.register_parameter(f"{layer}_{kind[0]}", nn.Parameter(stacked.clone()))

    def params(self) -> tuple[torch.Tensor, ...]:
        """The six stacked parameters in the order :class:`MLPRows` takes them."""
        return self.first_w, self.first_b, self.second_w, self.second_b, self.head_w, self.head_b

    def first_layer(self, extra: torch.Tensor | None = None) -> torch.Tensor:
        """[S, n_states (* E), H] the first layer's pre-activation at every state (and every row of ``extra``)."""
        n, S = self.n_states, self.first_w.shape[0]
        h = self.first_w[:, :n] + self.first_b[:, None, :]  # [S, n, H]
        if self.extra:
            e = torch.matmul(extra, self.first_w[:, n:])  # [S, E, H]
            if torch.is_grad_enabled():
                h = (h[:, :, None, :] + e[:, None]).reshape(S, -1, h.shape[-1])  # [S, n * E, H]
            else:  # written row-major at once (the broadcast sum may come out permuted, and reshape copy it)
                pairs = h.new_empty((S, n, len(extra), h.shape[-1]))
                h = torch.add(h[:, :, None, :], e[:, None], out=pairs).view(S, -1, h.shape[-1])
        return h

    def table(self, extra: torch.Tensor | None = None) -> torch.Tensor:
        """Every seed's :meth:`MLP.table`: outputs at every state (and every row of ``extra``), with grad.

        Args:
            extra: [E, extra] real inputs paired with every state (the same for every seed), or None.
        Returns:
            [S, n_states, out] without ``extra``; [S, n_states * E, out] with it, row ``s * E + e``.
        """
        h = tanh(self.first_layer(extra))
        h = tanh(torch.baddbmm(self.second_b[:, None, :], h, self.second_w.transpose(1, 2)))
        return torch.baddbmm(self.head_b[:, None, :], h, self.head_w.transpose(1, 2))

    @torch.no_grad()
    def activations(self, extra: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`table` without grad, with both hidden layers' outputs, for :meth:`rows` to read from.

        The three tables are written into the same buffers at every call (the next call
        overwrites them): fresh multi-megabyte tensors each update cost their page faults again.

        Returns:
            (a1 [S, R, H], a2 [S, R, H], out [S, R, out]), R = n_states (* E) rows as :meth:`table`'s.
        """
        n, (S, _, H) = self.n_states, self.first_w.shape
        R = n * (len(extra) if self.extra else 1)
        if getattr(self, "_tables", None) is None or self._tables[0].shape[1] != R:
            self._tables = (torch.empty(S, R, H), torch.empty(S, R, H), torch.empty(S, R, self.head_w.shape[1]))
        a1, a2, out = self._tables
        h = self.first_w[:, :n] + self.first_b[:, None, :]  # [S, n, H]
        if self.extra:
            e = torch.matmul(extra, self.first_w[:, n:])  # [S, E, H]
            torch.add(h[:, :, None, :], e[:, None], out=a1.view(S, n, len(extra), H))
        else:
            a1.copy_(h)
        tanh_(a1)
        tanh_(torch.baddbmm(self.second_b[:, None, :], a1, self.second_w.transpose(1, 2), out=a2))
        torch.baddbmm(self.head_b[:, None, :], a2, self.head_w.transpose(1, 2), out=out)
        return a1, a2, out

    def rows(self, states: torch.Tensor, extra: torch.Tensor | None, counts: list[int],
             table: tuple | None = None) -> torch.Tensor:
        """Every seed's :meth:`MLP.forward` on its own rows, with grad (:class:`MLPRows`).

        The rows of a seed are its own (the distinct inputs its batch visited), padded at the
        end to a common length that the other seeds set; the padding changes nothing in the
        seed's outputs nor in its gradients.

        Args:
            states: [S, M] long states; extra: [S, M, extra] real inputs, or None;
            counts: [S] each seed's rows before its padding;
            table: None, or ``(*self.activations(...), rows)`` with rows [S, M] of that table: the
                outputs are read from it (the same weights), not computed again.
        Returns:
            [S, M, out].
        """
        return MLPRows.apply(*self.params(), states, extra, counts, table)

    @torch.no_grad()
    def unstack(self, mlps: list[MLP]) -> None:
        """Copy seed i's slice of every stacked parameter into ``mlps[i]``."""
        for i, m in enumerate(mlps):
            for layer, kind in self.NAMES:
                value = getattr(self, f"{layer}_{kind[0]}")[i]
                getattr(getattr(m, layer), kind).copy_(value.T if (layer, kind) == ("first", "weight") else value)


class RMSprop:
    """:class:`torch.optim.RMSprop` (no momentum, not centred), the same steps bit for bit, faster where no gradient came.

    Rows of a one-hot network's first layer for states outside the batch have gradient 0 and a
    running average ``square_avg`` of 0, whose square root torch computes ~10x slower than that
    of a positive number. Any average below ``floor`` gives ``sqrt(avg) + eps == eps`` in float32
    (its root is 2^-30 eps, far below half an ulp of eps), so averages are clamped to ``floor``
    before the root: the step is unchanged.

    Args:
        params: the parameters; lr, alpha, eps: as torch's (alpha 0.99, eps 1e-8 its defaults).
    """

    def __init__(self, params, lr: float, alpha: float = 0.99, eps: float = 1e-8):
        self.params, self.lr, self.alpha, self.eps = list(params), lr, alpha, eps
        self.floor = (eps * 2.0 ** -30) ** 2
        self.state = {p: {"square_avg": torch.zeros_like(p)} for p in self.params}

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        for p in self.params:
            if p.grad is None:
                continue
            grad, square_avg = p.grad, self.state[p]["square_avg"]
            square_avg.mul_(self.alpha).addcmul_(grad, grad, value=1 - self.alpha)
            avg = square_avg.clamp_min(self.floor).sqrt_().add_(self.eps)
            p.addcdiv_(grad, avg, value=-self.lr)


def softmax(logits: np.ndarray) -> np.ndarray:
    """:func:`erl_lite.agent.softmax` (float64, the same values), its max over the last axis taken column by column.

    numpy reduces a last axis of 4 or 8 several times slower than it takes the maximum of its columns.
    Args:
        logits: [..., A] float32. Returns: [..., A] float64 probabilities.
    """
    z = logits.astype(np.float64)
    top = z[..., 0].copy()
    for j in range(1, z.shape[-1]):
        np.maximum(top, z[..., j], out=top)
    z -= top[..., None]
    np.exp(z, out=z)
    z /= z.sum(-1, keepdims=True)
    return z


def collect_together(transitions: np.ndarray, starts: np.ndarray, is_rw: np.ndarray, probs_hi: np.ndarray,
                     probs_low: np.ndarray, skill_length: int, num_skills: int,
                     rngs: list[np.random.Generator]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`erl_lite.domains.collect` for S seeds' walkers in one time loop.

    Seed i draws its uniforms from ``rngs[i]`` exactly as :func:`~erl_lite.domains.collect`
    draws them, and its walkers read its own policy tables (offset into one [S * n * |Omega|]
    table), so each seed's walkers take the steps :func:`~erl_lite.domains.collect` would.

    Args:
        transitions: [n_states, 4] next state per (state, action), shared by the seeds.
        starts: [S, N] start states; is_rw: [S, N] bool, walkers that follow mu.
        probs_hi: [S, n_states, |Omega|]; probs_low: [S, n_states, |Omega|, 4] (numpy float64).
        skill_length, num_skills: c and L; rngs: the S seeds' generators.
    Returns:
        (states [S, N, K+1], dirs [S, N, L], actions [S, N, K]) int64.
    """
    c, L = skill_length, num_skills
    S, N = starts.shape
    K, D, n = c * L, probs_hi.shape[-1], transitions.shape[0]
    cdf_hi = np.cumsum(probs_hi, -1).reshape(S * n, D)  # row i * n + s
    cdf_low = np.cumsum(probs_low, -1).reshape(S * n * D, 4)  # row (i * n + s) * D + delta
    cdf_hi[:, -1] = cdf_low[:, -1] = 1.0
    draws = [(r.random((L, N)), r.random((K, N)), r.integers(0, 4, size=(K, N))) for r in rngs]
    u_hi, u_low, mu_actions = (np.concatenate(d, axis=1) for d in zip(*draws))  # [L or K, S * N]
    next_row = ((transitions * D)[:, None, :] + np.arange(D)[None, :, None]).reshape(n * D, 4)
    next_row = (next_row[None] + (np.arange(S) * n * D)[:, None, None]).reshape(S * n * D, 4)
    cdf3 = np.ascontiguousarray(cdf_low[:, :3])
    u3 = u_low[:, :, None]
    rw = is_rw.reshape(-1)
    rows = np.empty((K + 1, S * N), dtype=np.int64)
    dirs = np.empty((S * N, L), dtype=np.int64)
    actions = np.empty((K, S * N), dtype=np.int64)
    s = (starts + np.arange(S)[:, None] * n).reshape(-1)  # global state rows i * n + s
    for k in range(L):
        delta = dirs[:, k] = np.minimum((cdf_hi[s] < u_hi[k][:, None]).sum(1), D - 1)
        row = rows[k * c] = s * D + delta
        for t in range(k * c, (k + 1) * c):
            a = actions[t] = np.where(rw, mu_actions[t], (cdf3[row] < u3[t]).sum(1))
            row = rows[t + 1] = next_row[row, a]
        s = row // D
    offset = (np.arange(S) * n)[:, None, None]
    states = (rows // D).T.reshape(S, N, K + 1) - offset
    return np.ascontiguousarray(states), dirs.reshape(S, N, L), np.ascontiguousarray(actions.T).reshape(S, N, K)


def distinct_pairs(rows: np.ndarray, skill: np.ndarray, num_rows: int) -> tuple[torch.Tensor, list[int], torch.Tensor]:
    """Each seed's distinct rows among its skill walkers' steps, padded to a common length.

    The rows are marked in a [S, num_rows] table (no sort): a row's index among its seed's
    distinct rows is the number of marked rows up to it. In numpy: these are small integer arrays.

    Args:
        rows: [S, N, K] int rows ``s * |Omega| + delta`` (< ``num_rows``) of every step;
        skill: [S, N] bool, the walkers that ran skills.
    Returns:
        (pairs [S, M] long: seed i's distinct rows in increasing order, then padding (row 0), M the
        largest count (at least 1); counts [S]: each seed's number of distinct rows; inverse [S, N, K]
        long: the index in ``pairs[i]`` of every step, 0 on random-walk rows).
    """
    rows, skill = np.asarray(rows), np.asarray(skill)
    S = rows.shape[0]
    flat = rows + (np.arange(S) * num_rows)[:, None, None]  # [S, N, K] rows of the seeds' tables end to end
    seen = np.zeros(S * num_rows, dtype=bool)
    seen[flat[skill]] = True
    rank = np.cumsum(seen.reshape(S, num_rows), 1).reshape(-1)  # marked rows of the seed up to each row, inclusive
    counts = rank.reshape(S, num_rows)[:, -1].tolist()
    inverse = np.where(skill[:, :, None], rank[flat] - 1, 0)
    uniq = np.flatnonzero(seen)
    pairs = np.zeros((S, max(1, *counts)), dtype=np.int64)
    pairs[uniq // num_rows, rank[uniq] - 1] = uniq % num_rows
    return torch.from_numpy(pairs), counts, torch.from_numpy(inverse)


def take(table: torch.Tensor, row: torch.Tensor, col: torch.Tensor | int | None = None) -> torch.Tensor:
    """Each seed's rows (or entries) of its own slice of a stacked table, by one flat gather.

    Args:
        table: [S, R, F]; row: [S, ...] long rows of seed i's slice; col: entries in those rows
            (long, broadcast against ``row``), or None for whole rows.
    Returns:
        [S, ..., F] rows, or [S, ...] entries ``table[i, row, col]``.
    """
    S, R, F = table.shape
    flat_row = row + (torch.arange(S) * R).view(S, *[1] * (row.dim() - 1))
    if col is None:  # index_select: a few times faster than advanced indexing here
        return table.reshape(S * R, F).index_select(0, flat_row.reshape(-1)).view(*row.shape, F)
    index = flat_row * F + col
    return table.reshape(-1).index_select(0, index.reshape(-1)).view(index.shape)


def masked_mean(x: torch.Tensor, mask: torch.Tensor, count: torch.Tensor) -> torch.Tensor:
    """[S] mean of ``x`` [S, ...] over the entries where ``mask`` [S, ...] (0/1 float) is 1; 0 where ``count`` is 0."""
    return (x * mask).flatten(1).sum(1) / count.clamp(min=1)


def dot_last(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``(a * b).sum(-1)`` over a small last axis (d), as d products added in order.

    torch reduces a last axis of 2 several times slower than two strided products and an add.
    Args:
        a, b: [..., d]. Returns: [...].
    """
    out = a[..., 0] * b[..., 0]
    for j in range(1, a.shape[-1]):
        out = out + a[..., j] * b[..., j]
    return out


def safe_norm(x: torch.Tensor) -> torch.Tensor:
    """:func:`erl_lite.losses.safe_norm` over the last axis, its squares summed by :func:`dot_last`. [..., d] -> [...]."""
    sq = dot_last(x, x)
    positive = sq > 0
    return torch.where(positive, torch.sqrt(torch.where(positive, sq, torch.ones_like(sq))), torch.zeros_like(sq))


def check_same_run(cfgs: list[ERLConfig]) -> None:
    """Raise a ValueError unless ``cfgs`` are gridworld configs that differ in ``seed`` only."""
    if not cfgs:
        raise ValueError("train_seeds needs at least one config")
    if type(cfgs[0]) is not ERLConfig:
        raise ValueError(f"train_seeds trains gridworld ERLConfigs only, got {type(cfgs[0]).__name__}")
    base = identity(replace(cfgs[0], seed=0))
    for cfg in cfgs[1:]:
        if type(cfg) is not ERLConfig or identity(replace(cfg, seed=0)) != base:
            raise ValueError("train_seeds trains configs that differ only in their seed; "
                             f"seed {cfg.seed}'s config differs from seed {cfgs[0].seed}'s")


@one_torch_thread
def train_seeds(cfgs: list[ERLConfig], progress: bool = True, timings: dict | None = None) -> list[dict]:
    """Algorithm 1 (as :func:`erl_lite.erl.train`) for S gridworld configs that differ only in ``seed``.

    Args:
        cfgs: S configs, equal but for their seed.
        progress: show a tqdm bar.
        timings: if a dict, the seconds spent in each phase are added to it (all seeds together).
    Returns:
        [S] dicts, seed i's with the keys and shapes of :func:`erl_lite.erl.train`'s result for
        ``cfgs[i]``. ``metrics["wall_s"]`` is the batch's wall time; ``ms_per_update`` is one
        seed's share of it (the batch's milliseconds per update divided by S).
    """
    check_same_run(cfgs)
    cfg, S = cfgs[0], len(cfgs)
    # --- seeding: seed i's draws come from its own two generators, in erl.train's order
    rngs = [np.random.default_rng(c.seed) for c in cfgs]
    gens = [torch.Generator().manual_seed(c.seed) for c in cfgs]

    # --- environment, priors, networks: one domain per seed (its prior, walkers, coverage and metrics)
    domains = [GridDomain(c, r) for c, r in zip(cfgs, rngs)]
    env, n = domains[0].env, domains[0].env.n_states
    for dom in domains:  # one maze for every seed: its all-pairs distances (pairwise_rank) are computed once
        dom.env = env
    c, L, N, D = cfg.skill_length, cfg.num_skills, cfg.num_walkers, cfg.num_directions
    K = c * L
    nets = [d.networks(g) for d, g in zip(domains, gens)]
    phi_nets, agents = [p for p, _ in nets], [a for _, a in nets]
    phi = StackedMLP(phi_nets)
    pi_hi, v_hi = StackedMLP([a.pi_hi for a in agents]), StackedMLP([a.v_hi for a in agents])
    pi_low, v_low = StackedMLP([a.pi_low for a in agents]), StackedMLP([a.v_low for a in agents])
    heads = (pi_hi, v_hi, pi_low, v_low)
    opt_phi = RMSprop(phi.parameters(), lr=cfg.lr)
    opt_agent = RMSprop([p for h in heads for p in h.parameters()], lr=cfg.lr)
    omega = agents[0].omega  # [|Omega|, d], the same for every seed
    boredom_weight = cfg.boredom_weight * cfg.boredom_scale
    step_ix = torch.arange(K).remainder(c)  # [K] index of each step within its skill
    skill_ix = torch.arange(L)  # [L]

    snap_at = snapshot_points(cfg.num_updates, cfg.num_snapshots)
    snapshots, history = [[] for _ in range(S)], [[] for _ in range(S)]
    rows = [None] * S
    start = time.perf_counter()
    bar = tqdm(range(1, cfg.num_updates + 1), desc=f"ERL {env.name} x {S} seeds", disable=not progress)
    clock = PhaseClock(timings)
    for update in bar:
        clock()
        # --- prior (Algorithm 1, line 5) and mu-or-skills (6-7), each seed from its own generator
        is_rw = np.empty((S, N), dtype=bool)
        for i, (dom, rng) in enumerate(zip(domains, rngs)):
            dom.next_batch(update, rng)
            is_rw[i] = rng.random(N) < cfg.p_rw

        # --- the policies at every input (as HierarchicalAgent.policy_tables): the collector samples from them
        any_skill = not is_rw.all()  # with no skill walker in the batch (p_rw = 1): no pi_low table, no A2C step
        hi_table = pi_hi.activations()  # ([S, n, H] twice, [S, n, |Omega|]): kept for the A2C step
        probs_hi = softmax(hi_table[2].numpy())
        if any_skill:
            low_table = pi_low.activations(omega)  # ([S, n * D, H] twice, [S, n * D, 4]): kept for the A2C step
            probs_low = softmax(low_table[2].numpy()).reshape(S, n, D, 4)
        else:  # the random walkers' actions do not read it
            probs_low = np.full((S, n, D, 4), 0.25)
        clock("tables")

        # --- collect (Algorithm 1, lines 4-14): S * N walkers in one time loop
        states, dirs_np, actions_np = collect_together(env.transitions, np.stack([d.starts for d in domains]),
                                                       is_rw, probs_hi, probs_low, c, L, rngs)
        for i, dom in enumerate(domains):
            dom.states = states[i, :, -1]
            dom.coverage.add(states[i])
        clock("collect")
        keys = torch.as_tensor(states)  # [S, N, K+1]
        dirs, actions = torch.as_tensor(dirs_np), torch.as_tensor(actions_np)  # [S, N, L], [S, N, K]
        skill = torch.as_tensor(~is_rw, dtype=torch.float32)  # [S, N]
        num_skill = skill.sum(1)  # [S] B_s

        # --- intrinsic rewards, eq. (2) and eq. (3), from the current phi
        phi_tab = phi.table()  # [S, n, d], with grad for the representation step
        phi_k = take(phi_tab, keys)  # [S, N, K+1, d] along every walk, with grad
        steps = phi_k[:, :, 1:] - phi_k[:, :, :-1]  # [S, N, K, d]: phi(s_tp1) - phi(s_t)
        step, phi_kd = steps.detach(), phi_k.detach()
        delta = omega.index_select(0, dirs.repeat_interleave(c, -1).view(-1)).view(S, N, K, -1)  # [S, N, K, d]
        norm = safe_norm(step) * safe_norm(delta)
        dot = dot_last(delta, step)
        r_low = torch.where(norm > 0, dot / torch.where(norm > 0, norm, torch.ones_like(norm)),
                            torch.zeros_like(norm))  # [S, N, K]
        r_hi = cfg.hi_reward_scale * safe_norm(phi_kd[:, :, -1] - phi_kd[:, :, 0])[:, :, None].expand(-1, -1, L)

        clock("rewards")

        # --- A2C with Monte-Carlo returns (Algorithm 1, line 15): masked means over the skill walkers, their
        # gradients by hand (policy_terms, value_terms) and taken through each network by rows_backward
        # (none when no seed has a skill walker in the batch: every seed's step would be undone by restore)
        if any_skill:
            with torch.no_grad():
                # pi_low and V_low on each seed's distinct (state, direction) pairs of its skill steps
                pairs, counts, inverse = distinct_pairs(states[:, :, :-1] * D + dirs_np.repeat(c, -1), ~is_rw, n * D)
                u_s = pairs // D  # [S, M]
                u_delta = omega.index_select(0, (pairs % D).view(-1)).view(*pairs.shape, -1)  # [S, M, d]
                # pi_low's outputs at the pairs are the table's the collector read (the same weights)
                logits_low, saved_pi_low = rows_forward(pi_low.params(), u_s, u_delta, (*low_table, pairs))  # [S, M, 4]
                values_low, saved_v_low = rows_forward(v_low.params(), u_s, u_delta)  # [S, M, c]
                g_low = mc_returns(r_low.reshape(S, N * L, c), 1.0).reshape(S, N * K)
                w_low = (skill / (num_skill * K).clamp(min=1)[:, None])[:, :, None].expand(-1, -1, K).reshape(S, N * K)
                at_low = inverse.reshape(S, N * K)
                v, vl_low, d_values_low = value_terms(values_low, at_low, step_ix.repeat(N).expand(S, -1), w_low, g_low,
                                                      cfg.value_coef)  # V_low(s_t, delta)[t]
                pl_low, ent_low, d_logits_low = policy_terms(logits_low, at_low, actions.reshape(S, N * K), w_low,
                                                             g_low - v, cfg.entropy_low)
                # pi_hi and V_hi on each seed's distinct states where a skill started (pi_hi's read from its table)
                starts, counts_hi, inverse_hi = distinct_pairs(states[:, :, :-1:c], ~is_rw, n)  # [S, M_hi], [S, N, L]
                logits_hi, saved_pi_hi = rows_forward(pi_hi.params(), starts, None, (*hi_table, starts))
                values_hi, saved_v_hi = rows_forward(v_hi.params(), starts, None)  # [S, M_hi, L]
                w_hi = (skill / (num_skill * L).clamp(min=1)[:, None])[:, :, None].expand(-1, -1, L).reshape(S, N * L)
                at_hi, g_hi = inverse_hi.reshape(S, N * L), r_hi.reshape(S, N * L)
                v_h, vl_hi, d_values_hi = value_terms(values_hi, at_hi, skill_ix.repeat(N).expand(S, -1), w_hi, g_hi,
                                                      cfg.value_coef)  # V_hi(s_k)[k]
                pl_hi, ent_hi, d_logits_hi = policy_terms(logits_hi, at_hi, dirs.reshape(S, N * L), w_hi, g_hi - v_h,
                                                          cfg.entropy_hi)
                loss_agent = (pl_low - cfg.entropy_low * ent_low + cfg.value_coef * vl_low
                              + pl_hi - cfg.entropy_hi * ent_hi + cfg.value_coef * vl_hi)  # [S]
            check_finite_seeds(loss_agent, "A2C", update, cfgs)
            no_skills = [i for i in range(S) if num_skill[i] == 0]  # erl.train takes no A2C step for these
            kept = [[(p, p.detach()[i].clone(), {k: t[i].clone() for k, t in opt_agent.state[p].items()
                                                if torch.is_tensor(t) and t.dim()}) for p in opt_agent.state]
                    for i in no_skills]
            clock("a2c loss")
            with torch.no_grad():  # seed i's weights get the gradient of seed i's loss only
                for net, saved, grad, rows_of in ((pi_low, saved_pi_low, d_logits_low, counts),
                                                  (v_low, saved_v_low, d_values_low, counts),
                                                  (pi_hi, saved_pi_hi, d_logits_hi, counts_hi),
                                                  (v_hi, saved_v_hi, d_values_hi, counts_hi)):
                    for param, g in zip(net.params(), rows_backward(saved, grad, rows_of)):
                        param.grad = g
            clock("a2c backward")
            opt_agent.step()
            restore(kept, no_skills, opt_agent)
            clock("a2c step")

        # --- representation, eq. (6) on D_mu and D_s (Algorithm 1, line 16)
        # a skill trajectory's steps are c consecutive steps of its walk, (u, v) one step of a random walk
        sq = dot_last(steps, steps)  # [S, N, K] ||phi(s_tp1) - phi(s_t)||^2
        lengths = (safe_norm(steps) if cfg.boredom_norm == "l2" else sq).view(S, N, L, c).sum(-1)  # [S, N, L]
        loss_bored = masked_mean(lengths, skill[:, :, None].expand(-1, -1, L), num_skill * L)  # [S] eq. (5)
        rw = 1.0 - skill[:, :, None].expand(-1, -1, K)  # [S, N, K] random-walk pairs (u, v)
        y = np.zeros((S, N, K), dtype=np.int64)
        for i, rng in enumerate(rngs):  # (x, y): the same permutation of seed i's u as erl.train draws
            u_i = states[i, is_rw[i], :-1].reshape(-1)
            if len(u_i):
                y[i, is_rw[i]] = u_i[rng.permutation(len(u_i))].reshape(-1, K)
        count_rw = (N - num_skill) * K
        attract = masked_mean(sq, rw, count_rw)
        repulse = masked_mean(torch.exp(-safe_norm(phi_k[:, :, :-1] - take(phi_tab, torch.as_tensor(y)))), rw, count_rw)
        has_rw, has_skill = (count_rw > 0).float(), (num_skill > 0).float()
        loss_rep = has_rw * (attract + cfg.beta * repulse) + boredom_weight * has_skill * loss_bored  # [S]
        check_finite_seeds(loss_rep, "representation", update, cfgs)
        opt_phi.zero_grad(set_to_none=True)
        loss_rep.sum().backward()
        opt_phi.step()
        clock("representation")

        # --- logging and snapshots, per seed
        last = update == cfg.num_updates
        if update % cfg.log_every == 0 or last or update in snap_at:
            with torch.no_grad():
                embeddings = phi.table().numpy().astype(np.float32)  # [S, n, d]
            for i, dom in enumerate(domains):
                if update in snap_at:
                    snapshots[i].append(embeddings[i])
                if update % cfg.log_every == 0 or last:
                    no = num_skill[i] == 0
                    rows[i] = dict(update=update, env_steps=update * N * L * c,
                                   **dom.log_row(Batch(states[i], dirs_np[i], actions_np[i], is_rw[i], states[i]),
                                                 embeddings[i], None, float("nan")),
                                   loss_rep=loss_rep[i].item(), loss_boredom=loss_bored[i].item(),
                                   entropy_hi=float("nan") if no else ent_hi[i].item(),
                                   entropy_low=float("nan") if no else ent_low[i].item(),
                                   wall_s=time.perf_counter() - start)
                    if update % cfg.log_every == 0:
                        history[i].append(rows[i])
            if update % cfg.log_every == 0 or last:
                bar.set_postfix(rank=" ".join(f"{r['dynamics_rank']:.2f}" for r in rows), refresh=False)
        clock("logging")
    bar.close()

    # --- per seed, the result erl.train returns
    wall = time.perf_counter() - start
    for stacked, mlps in ((phi, phi_nets), (pi_hi, [a.pi_hi for a in agents]), (v_hi, [a.v_hi for a in agents]),
                          (pi_low, [a.pi_low for a in agents]), (v_low, [a.v_low for a in agents])):
        stacked.unstack(mlps)
    out = []
    for i, dom in enumerate(domains):
        metrics = dict(rows[i], wall_s=wall, **dom.final_metrics(embeddings[i]),
                       ms_per_update=1000.0 * wall / cfg.num_updates / S)
        out.append(dict(embedding=embeddings[i], snapshot_updates=snap_at[:len(snapshots[i])].astype(np.int64),
                        snapshots=np.stack(snapshots[i]).astype(np.float32), history=history[i], metrics=metrics,
                        networks=dict(phi=phi_nets[i].state_dict(), agent=agents[i].state_dict())))
    return out


def check_finite_seeds(values: torch.Tensor, name: str, update: int, cfgs: list[ERLConfig]) -> None:
    """:func:`erl_lite.erl.check_finite` for [S] losses, naming the seed that diverged."""
    bad = ~torch.isfinite(values)
    if bool(bad.any()):
        i = int(bad.nonzero()[0, 0])
        raise RuntimeError(f"the {name} loss is {values[i].item()} at update {update} (seed {cfgs[i].seed}): "
                           "training diverged (check lr, beta and boredom_weight)")


@torch.no_grad()
def restore(kept: list, seeds: list[int], opt: torch.optim.Optimizer) -> None:
    """Put back the weights and optimiser state of ``seeds`` that ``kept`` saved before a step they take no part in."""
    for i, saved in zip(seeds, kept):
        for p, value, state in saved:
            p[i] = value
            for k, t in state.items():
                opt.state[p][k][i] = t
