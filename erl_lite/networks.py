"""The MLPs of Appendix B.1: one-hot state (+ extra inputs) -> 128 tanh -> 128 tanh -> out.

Every network of the paper reads a one-hot state. A linear layer applied to a
one-hot vector picks one column of its weight, so :class:`MLP` computes its
first layer as a row lookup (``W.T[s]``, as ``nn.Embedding`` does) plus the
linear map of the extra inputs (the direction ``delta`` of ``pi_low``). The
network is the same function of the same parameters as
``Linear(n_states + extra) -> tanh -> Linear -> tanh -> Linear`` on
``concat(one_hot(s), extra)`` (``tests/test_agent.py`` checks it), without
ever building the ``[B, n_states]`` one-hot matrix.

Initialisation is PyTorch's ``nn.Linear`` default (uniform in
``+-1/sqrt(fan_in)``), drawn from the ``torch.Generator`` passed in, never
from the global generator.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import torch
from torch import nn


def one_torch_thread(fn):
    """Decorator: run ``fn`` with one torch thread, then restore the caller's setting.

    The networks work on a few hundred rows at a time, where a second thread only
    adds synchronisation; two independent runs in two processes use two cores better.
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            return fn(*args, **kwargs)
        finally:
            torch.set_num_threads(threads)
    return wrapper


_MINUS_ONE = torch.tensor(-1.0)


def _tanh_values(x: torch.Tensor) -> torch.Tensor:
    """``2 sigmoid(2x) - 1``: tanh's values, in float rounding (within 2e-7 of ``torch.tanh`` in float32)."""
    return torch.add(_MINUS_ONE, torch.sigmoid(x + x), alpha=2)


class _Tanh(torch.autograd.Function):
    """tanh with the values of :func:`_tanh_values` and torch's own backward ``g (1 - y^2)``."""

    @staticmethod
    def forward(ctx, x):  # ctx in forward, not setup_context: torch binds a setup_context Function's
        y = _tanh_values(x)  # arguments with inspect.signature on every call (40 us, as long as the op)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return torch.ops.aten.tanh_backward(grad, y)


def tanh(x: torch.Tensor) -> torch.Tensor:
    """The networks' activation: ``tanh(x) = 2 sigmoid(2x) - 1``, computed as the right-hand side.

    The same function as ``torch.tanh``; on this project's CPUs torch's float32 tanh kernel costs
    3-4 times its sigmoid (``benchmarks/tanh.py``), and tanh was the largest single cost of an
    update of Algorithm 1 after the matrix products. The backward is torch's (``tanh_backward``
    on the output), so autograd and the hand-written backward of :mod:`erl_lite.seeds_together`
    take the same gradient.

    Args:
        x: any shape. Returns: the same shape.
    """
    if x.requires_grad and torch.is_grad_enabled():
        return _Tanh.apply(x)
    return _tanh_values(x)


def tanh_(x: torch.Tensor) -> torch.Tensor:
    """:func:`tanh` in place (no grad): the same values, without a new tensor."""
    return x.add_(x).sigmoid_().mul_(2).sub_(1)


class Tanh(nn.Module):
    """:func:`tanh` as a module (for ``nn.Sequential``)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return tanh(x)


def init_linear(layer: nn.Linear, generator: torch.Generator) -> nn.Linear:
    """``nn.Linear``'s default init (U(+-1/sqrt(fan_in)) for weight and bias) from ``generator``."""
    bound = 1.0 / math.sqrt(layer.in_features)
    with torch.no_grad():
        layer.weight.uniform_(-bound, bound, generator=generator)
        layer.bias.uniform_(-bound, bound, generator=generator)
    return layer


class MLP(nn.Module):
    """Appendix B.1 network: ``[one_hot(s), extra] -> hidden tanh -> hidden tanh -> out``.

    Args:
        n_states: size of the one-hot input.
        out: output size (d for phi, |Omega| for pi_hi, 4 for pi_low, ...).
        hidden: width of the two hidden layers (128 in the paper).
        extra: size of the real-valued input concatenated to the one-hot (0 if none).
        generator: the torch.Generator that draws the initial weights.
    """

    def __init__(self, n_states: int, out: int, hidden: int = 128, extra: int = 0,
                 generator: torch.Generator | None = None):
        super().__init__()
        generator = torch.Generator().manual_seed(0) if generator is None else generator
        self.n_states, self.extra = n_states, extra
        linear = lambda i, o: init_linear(nn.utils.skip_init(nn.Linear, i, o), generator)  # noqa: E731
        self.first = linear(n_states + extra, hidden)
        self.second = linear(hidden, hidden)
        self.head = linear(hidden, out)

    def forward(self, states: torch.Tensor, extra: torch.Tensor | None = None) -> torch.Tensor:
        """Outputs for a batch.

        Args:
            states: [B] long state indices (the one-hot inputs).
            extra: [B, extra] real inputs, or None when ``extra == 0``.
        Returns:
            [B, out].
        """
        w = self.first.weight  # [hidden, n_states + extra]
        h = nn.functional.embedding(states, w[:, :self.n_states].t()) + self.first.bias
        if self.extra:
            h = h + extra @ w[:, self.n_states:].t()
        h = tanh(h)
        h = tanh(self.second(h))
        return self.head(h)

    def table(self, extra: torch.Tensor | None = None) -> torch.Tensor:
        """Outputs at every state (and every row of ``extra``), with grad.

        The first layer is broadcast, ``W_s.T[:, None] + (extra @ W_e.T)[None]``,
        instead of looked up pair by pair.

        Args:
            extra: [E, extra] real inputs to pair with every state, or None.
        Returns:
            [n_states, out] without ``extra``, [n_states, E, out] with it.
        """
        w = self.first.weight
        h = w[:, :self.n_states].t() + self.first.bias  # [n, hidden]
        if self.extra:
            h = (h[:, None, :] + (extra @ w[:, self.n_states:].t())[None]).reshape(-1, h.shape[-1])
        h = tanh(h)
        h = tanh(self.second(h))
        out = self.head(h)
        return out.view(self.n_states, len(extra), -1) if self.extra else out

    def forward_one_hot(self, x: torch.Tensor) -> torch.Tensor:
        """The same network as a plain MLP on ``x = [one_hot(s), extra]`` [B, n_states + extra]."""
        h = tanh(self.first(x))
        h = tanh(self.second(h))
        return self.head(h)


def directions(num_directions: int = 8, dim: int = 2) -> np.ndarray:
    """Omega of Appendix B.1: [|Omega|, dim] unit vectors (cos 2k pi/n, sin 2k pi/n), k = 0..n-1.

    The paper uses d = 2. For d > 2 the same circle lies in the plane of the first two
    coordinates (the skills move in that plane; the other features are learned by eq. (6)
    only); for d = 1 the directions alternate +1, -1.
    """
    if dim == 1:
        return np.where(np.arange(num_directions) % 2 == 0, 1.0, -1.0)[:, None].astype(np.float32)
    angle = 2.0 * np.pi * np.arange(num_directions) / num_directions
    omega = np.zeros((num_directions, dim), dtype=np.float32)
    omega[:, 0], omega[:, 1] = np.cos(angle), np.sin(angle)
    return omega


class DenseMLP(nn.Module):
    """Appendix B network on a real-valued input: ``x -> hidden tanh -> hidden tanh -> out``.

    Args:
        inp: input size (the MuJoCo mazes' positions and observations); out, hidden, generator as :class:`MLP`.
    """

    def __init__(self, inp: int, out: int, hidden: int = 128, generator: torch.Generator | None = None):
        super().__init__()
        generator = torch.Generator().manual_seed(0) if generator is None else generator
        layer = lambda i, o: init_linear(nn.utils.skip_init(nn.Linear, i, o), generator)  # noqa: E731
        self.net = nn.Sequential(layer(inp, hidden), Tanh(), layer(hidden, hidden), Tanh(), layer(hidden, out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, inp] -> [B, out]."""
        return self.net(x)


class Representation(MLP):
    """phi: S -> R^d, the representation network (linear output of size d)."""

    def __init__(self, n_states: int, dim: int = 2, hidden: int = 128,
                 generator: torch.Generator | None = None):
        super().__init__(n_states, dim, hidden, generator=generator)

    def table(self) -> torch.Tensor:
        """phi of every state: [n_states, d] (one forward, with grad)."""
        return super().table()
