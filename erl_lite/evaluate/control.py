"""Control on a frozen representation (Section 4.1.2, Figure 5, Appendix B.1.2).

A deep actor-critic whose only input is the representation: a trunk of two
64-unit tanh layers on ``phi(s)`` feeds a linear critic head and a softmax
action head over the 4 moves. Trained by A2C with Monte-Carlo returns
(:func:`erl_lite.evaluate.task.train_agent`). Unlike the one-hot actor of
:mod:`erl_lite.evaluate.lfa`, this policy can tell two states apart only if
the representation does: states that phi maps close together get close action
probabilities.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ..networks import Tanh, init_linear


class DeepAgent(nn.Module):
    """``phi(s) -> 64 tanh -> 64 tanh -> (4 logits, V)``, phi frozen.

    Args:
        features: [n_states, d] the (normalised) representation, frozen.
        hidden: width of the trunk's two tanh layers (64 in the paper).
        generator: torch.Generator for the initial weights.
    """

    def __init__(self, features: np.ndarray, hidden: int = 64, generator: torch.Generator | None = None):
        super().__init__()
        generator = torch.Generator().manual_seed(0) if generator is None else generator
        features = torch.as_tensor(np.asarray(features), dtype=torch.float32)
        self.register_buffer("features", features)  # [n, d]
        d = features.shape[1]
        self.trunk = nn.Sequential(init_linear(nn.Linear(d, hidden), generator), Tanh(),
                                   init_linear(nn.Linear(hidden, hidden), generator), Tanh())
        self.policy_head = init_linear(nn.Linear(hidden, 4), generator)
        self.value_head = init_linear(nn.Linear(hidden, 1), generator)

    def tables(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [n_states, 4], values [n_states]) at every state."""
        h = self.trunk(self.features)
        return self.policy_head(h), self.value_head(h).squeeze(-1)
