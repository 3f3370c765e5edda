"""Actor and critic: three hidden layers of 256 ReLU units, Xavier-uniform weights, zero biases.

The actor maps the normalised [observation, goal] to an action in [-1, 1] (tanh, max_u = 1); the
critic maps [observation, goal, action] to Q.
"""
from __future__ import annotations

import torch
from torch import nn


def mlp(n_in: int, n_out: int, hidden: int = 256, layers: int = 3) -> nn.Sequential:
    modules: list[nn.Module] = []
    width = n_in
    for _ in range(layers):
        modules += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    modules.append(nn.Linear(width, n_out))
    for module in modules:
        if isinstance(module, nn.Linear):
            nn.init.xavier_uniform_(module.weight)
            nn.init.zeros_(module.bias)
    return nn.Sequential(*modules)


class Actor(nn.Module):
    def __init__(self, n_in: int, n_action: int, hidden: int = 256, layers: int = 3):
        super().__init__()
        self.body = mlp(n_in, n_action, hidden, layers)

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.body(inputs))


class Critic(nn.Module):
    def __init__(self, n_in: int, n_action: int, hidden: int = 256, layers: int = 3):
        super().__init__()
        self.body = mlp(n_in + n_action, 1, hidden, layers)

    def forward(self, inputs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.body(torch.cat([inputs, action], dim=-1))
