"""The rate gate's ranking loss: the cross-entropy from the gate's weights to the softmax of its members' ranks."""

import math

import numpy as np
import pytest
import torch

from stewart.model.rate_gate import MemoryGate, ranking_loss


def test_the_ranking_loss_is_the_cross_entropy_to_the_softmax_of_the_ranks_over_the_full_members():
    log_weights = torch.log(torch.tensor([0.5, 0.5, 0.0])).expand(1, 6, 2, 3)  # the third member not full
    ranks = torch.tensor([0.0, math.log(2.0), -5.0]).view(1, 3, 1, 1).expand(1, 3, 2, 6)
    loss = ranking_loss(log_weights, ranks, temperature=1.0)
    target = np.array([2 / 3, 1 / 3])  # 1 : 1/2, twice the mean square at temperature 1; the third not in it
    assert float(loss) == pytest.approx(-(target * np.log([0.5, 0.5])).sum(), rel=1e-6)


def test_a_member_never_full_has_no_part_in_the_ranks_target():
    log_weights = torch.log(torch.tensor([0.25, 0.75])).expand(1, 6, 2, 2)
    ranks = torch.tensor([0.0, math.inf]).view(1, 2, 1, 1).expand(1, 2, 2, 6)
    assert float(ranking_loss(log_weights, ranks, 0.1)) == pytest.approx(-math.log(0.25), rel=1e-6)


def test_the_ranking_loss_is_least_where_the_weights_are_its_target():
    ranks = torch.tensor([0.0, 0.1, 0.3]).view(1, 3, 1, 1).expand(1, 3, 2, 6)
    target = torch.softmax(-ranks[0, :, 0, 0] / 0.1, 0)
    logits = torch.log(target).repeat(1, 6, 2, 1).requires_grad_()
    ranking_loss(torch.log_softmax(logits, -1), ranks, 0.1).backward()
    assert float(logits.grad.abs().max()) < 1e-6


def test_a_gate_trained_on_the_ranks_weighs_most_the_member_it_weighed_least():
    torch.manual_seed(0)
    k = 3
    gate = MemoryGate(k, 1, 8, np.zeros((6, k)), np.ones((6, k)))
    with torch.no_grad():
        gate.l3.bias.copy_(torch.tensor([8.0, 0.0, -8.0] * 2))  # the first member all but alone
    packed = torch.cat([torch.randn(64, 6 * k), torch.randn(64, k * 12), torch.ones(64, k)], dim=1)
    ranks = torch.tensor([2.0, 1.0, 0.0]).view(1, k, 1, 1).expand(64, k, 2, 6)  # the third the best
    optimiser = torch.optim.Adam(gate.parameters(), lr=0.05)
    for _ in range(200):
        optimiser.zero_grad()
        ranking_loss(gate.weighted(packed)[1], ranks, 0.1).backward()
        optimiser.step()
    weights = gate.weighted(packed)[1].detach().exp()
    assert float(weights[..., 2].min()) > 0.9
