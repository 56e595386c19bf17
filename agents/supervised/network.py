"""The network (``VBNetwork``: an MLP with a mean and a variance output), its beta-NLL loss
(``beta_nll``) and its training loop (AdamW, shuffled mini-batches, cosine decay).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from cnc_gym.agents.supervised.config import FitConfig

#: Variance floor of the network's head, in standardised target units (std 1 % of VB's).
VAR_FLOOR = 1e-4
#: beta of the beta-NLL loss (0: plain Gaussian NLL; 1: the mean's gradient of a squared error).
NLL_BETA = 0.5
#: The cosine schedule ends at this fraction of the initial learning rate.
LR_FINAL_FRACTION = 0.05


class VBNetwork(nn.Module):
    """MLP (SiLU) with two outputs: the standardised VB mean and its variance (> VAR_FLOOR)."""

    def __init__(self, n_inputs: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = n_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.SiLU()]
            width = h
        layers.append(nn.Linear(width, 2))
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.body(x)
        return out[:, 0], nn.functional.softplus(out[:, 1]) + VAR_FLOOR


def beta_nll(mean: torch.Tensor, var: torch.Tensor, target: torch.Tensor, beta: float = NLL_BETA) -> torch.Tensor:
    """Mean beta-NLL: (log var + (y - mean)^2 / var) / 2, each row weighted by var^beta (detached)."""
    nll = 0.5 * (torch.log(var) + (target - mean) ** 2 / var)
    return (nll * var.detach() ** beta).mean()


def _train(net: VBNetwork, x: torch.Tensor, y: torch.Tensor, config: "FitConfig",
           generator: torch.Generator) -> None:
    """AdamW on the beta-NLL, shuffled mini-batches, cosine learning-rate decay."""
    n = x.shape[0]
    batch = min(config.batch_size, n)
    steps_per_epoch = math.ceil(n / batch)
    optimiser = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs * steps_per_epoch,
                                                          eta_min=config.lr * LR_FINAL_FRACTION)
    net.train()
    for _ in range(config.epochs):
        order = torch.randperm(n, generator=generator) if batch < n else torch.arange(n)
        for k in range(steps_per_epoch):
            idx = order[k * batch : (k + 1) * batch]
            mean, var = net(x[idx])
            loss = beta_nll(mean, var, y[idx])
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
    net.eval()
