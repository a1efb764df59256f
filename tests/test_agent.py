import math

import numpy as np
import pytest
import torch
from torch.testing import assert_close

from erl_lite.agent import (HierarchicalAgent, a2c_terms, high_level_rewards, low_level_rewards,
                            mc_returns)
from erl_lite.losses import boredom_loss
from erl_lite.networks import MLP, Representation, Tanh, directions, tanh, tanh_


def test_lookup_mlp_is_the_one_hot_mlp():
    g = torch.Generator().manual_seed(0)
    net = MLP(5, 3, hidden=8, extra=2, generator=g)
    states = torch.tensor([0, 4, 2, 2])
    extra = torch.randn(4, 2, generator=g)
    x = torch.cat([torch.nn.functional.one_hot(states, 5).float(), extra], 1)
    assert_close(net(states, extra), net.forward_one_hot(x))
    table = net.table(extra[:2])  # [5 states, 2 extras, 3]
    assert table.shape == (5, 2, 3)
    assert_close(table[4, 1], net(torch.tensor([4]), extra[1:2])[0])
    phi = Representation(5, 2, hidden=8, generator=g)
    assert_close(phi.table(), phi(torch.arange(5)))


def test_the_networks_tanh_is_tanh_with_torchs_backward():
    x = torch.linspace(-12, 12, 20001)
    assert_close(tanh(x), torch.tanh(x), atol=3e-7, rtol=0)  # 2 sigmoid(2x) - 1, float32 rounding
    assert tanh(x).abs().max() <= 1
    assert torch.equal(tanh_(x.clone()), tanh(x)) and torch.equal(Tanh()(x), tanh(x))
    xg = x.clone().requires_grad_()
    (grad,) = torch.autograd.grad(tanh(xg), xg, torch.ones_like(x))
    assert torch.equal(grad, torch.ops.aten.tanh_backward(torch.ones_like(x), tanh(x)))  # torch's, on the output
    assert_close(grad, 1 - torch.tanh(x) ** 2, atol=1e-6, rtol=0)
    x64 = torch.linspace(-3, 3, 61, dtype=torch.float64).requires_grad_()
    assert_close(tanh(x64), torch.tanh(x64), atol=1e-15, rtol=0)
    assert torch.autograd.gradcheck(tanh, (x64,))


def test_init_comes_from_the_generator_only():
    a = MLP(4, 2, hidden=8, generator=torch.Generator().manual_seed(3))
    torch.manual_seed(123)  # the global generator must not matter
    b = MLP(4, 2, hidden=8, generator=torch.Generator().manual_seed(3))
    for p, q in zip(a.parameters(), b.parameters()):
        assert torch.equal(p, q)
    bound = 1 / math.sqrt(4)
    assert a.first.weight.abs().max() <= bound


def test_omega_is_eight_unit_directions():
    omega = directions(8)
    assert omega.shape == (8, 2)
    assert_close(torch.as_tensor(omega[0]), torch.tensor([1.0, 0.0]))
    assert_close(torch.as_tensor(omega[2]), torch.tensor([0.0, 1.0]), atol=1e-7, rtol=0)
    assert_close(torch.as_tensor(omega[5]), torch.tensor([-1.0, -1.0]) / math.sqrt(2))
    assert_close(torch.as_tensor(np.linalg.norm(omega, axis=1)), torch.ones(8))


def test_low_level_reward_eq2_by_hand():
    phi = torch.tensor([[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]])
    s = torch.tensor([0, 1, 2, 0, 1])
    sp1 = torch.tensor([1, 2, 2, 1, 0])  # the third transition bumps into a wall
    diag = 1 / math.sqrt(2)
    delta = torch.tensor([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [diag, diag], [1.0, 0.0]])
    r = low_level_rewards(phi[s], phi[sp1], delta)
    assert_close(r, torch.tensor([1.0, 0.0, 0.0, diag, -1.0]))


def test_high_level_reward_eq3_by_hand():
    first = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
    final = torch.tensor([[3.0, 4.0], [1.0, 1.0]])
    assert_close(high_level_rewards(first, final, 3), torch.tensor([[5.0, 5.0, 5.0], [0.0, 0.0, 0.0]]))


def test_mc_returns_by_hand():
    rewards = torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 4.0]])
    assert_close(mc_returns(rewards, 1.0), torch.tensor([[6.0, 5.0, 3.0], [4.0, 4.0, 4.0]]))
    assert_close(mc_returns(rewards, 0.5), torch.tensor([[2.75, 3.5, 3.0], [1.0, 2.0, 4.0]]))


def test_a2c_terms_by_hand():
    logp = torch.log(torch.tensor([0.5, 0.25]))
    policy, value, entropy = a2c_terms(logp, torch.tensor([1.0, 2.0]), torch.tensor([3.0, 1.0]),
                                       torch.tensor([1.0, 1.0]))
    assert_close(policy, torch.tensor(-(math.log(0.5) * 2.0 + math.log(0.25) * 0.0) / 2))
    assert_close(value, torch.tensor(2.0))
    assert_close(entropy, torch.tensor(1.5))


def test_policy_tables_are_the_policies():
    agent = HierarchicalAgent(4, skill_length=2, num_skills=2, hidden=8,
                              generator=torch.Generator().manual_seed(0))
    probs_hi, probs_low = agent.policy_tables()
    assert probs_hi.shape == (4, 8) and probs_low.shape == (4, 8, 4)
    np.testing.assert_allclose(probs_hi.sum(-1), 1.0, rtol=1e-6)
    expected = torch.softmax(agent.pi_low(torch.tensor([2]), agent.omega[[5]]), -1)[0]
    np.testing.assert_allclose(probs_low[2, 5], expected.detach().numpy(), rtol=1e-5)


def test_policy_gradient_favours_the_rewarded_move():
    # one skill of c=2 steps on 3 states; every step gets reward 1, so the moves taken become likelier
    agent = HierarchicalAgent(3, skill_length=2, num_skills=1, hidden=16,
                              generator=torch.Generator().manual_seed(0))
    opt = torch.optim.SGD(agent.parameters(), lr=0.1)
    states, dirs, actions = torch.tensor([[0, 1, 2]]), torch.tensor([[0]]), torch.tensor([[3, 3]])
    before = agent.policy_tables()[1][0, 0, 3]
    for _ in range(5):
        loss, _ = agent.loss(states, dirs, actions, torch.ones(1, 2), torch.ones(1, 1),
                             entropy_hi=0.0, entropy_low=0.0, value_coef=0.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert agent.policy_tables()[1][0, 0, 3] > before


@pytest.mark.parametrize("norm", ["l2", "sq"])
def test_a_boredom_step_shortens_skill_trajectories(norm):
    phi = Representation(6, 2, hidden=16, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        phi.head.weight.mul_(50.0)  # spread the initial embedding so the skill has a length
    skills = torch.tensor([[0, 1, 2, 3, 4, 5], [5, 4, 3, 3, 2, 1]])  # [B=2, c+1=6]

    def length():
        e = phi.table()[skills]
        return (e[:, 1:] - e[:, :-1]).norm(dim=-1).sum(1).mean()

    opt = torch.optim.SGD(phi.parameters(), lr=1e-5)  # a small step: first order holds
    before = length().item()
    loss = boredom_loss(phi.table()[skills], norm)
    opt.zero_grad()
    loss.backward()
    opt.step()
    assert length().item() < before


def test_omega_beyond_the_plane():
    omega = directions(8, dim=3)
    assert omega.shape == (8, 3) and (omega[:, 2] == 0).all()
    np.testing.assert_allclose(omega[:, :2], directions(8))
    assert directions(4, dim=1)[:, 0].tolist() == [1.0, -1.0, 1.0, -1.0]
