"""TorchScript export of a trained policy.

``policy.pt`` holds ``forward(observation, desired_goal) -> action``: raw env observation and goal in,
raw action in [-1, 1] out; the learner's normalisation (``normalizer.normalize``: input clip
+-200, the trainer's running statistics, clip +-5) and the tanh actor inside. It accepts one
observation (obs_dim,) or a batch (..., obs_dim). The string attribute ``metadata_json`` describes it (env id and version, control
mode, method, dimensions and layouts, k_max). Load it with ``torch.jit.load`` alone.
"""

import copy
import io
import json
import os
from pathlib import Path

import torch
from torch import nn

from scape.learner.ddpg_bc import DDPGBC
from scape.learner.normalizer import normalize


class _Policy(nn.Module):
    metadata_json: str

    def __init__(self, agent: DDPGBC, metadata_json: str, body_state: dict | None = None):
        super().__init__()
        self.body = copy.deepcopy(agent.actor.body).eval()
        if body_state:
            self.body.load_state_dict(body_state)
        for p in self.body.parameters():
            p.requires_grad_(False)
        self.register_buffer("o_mean", agent.o_norm.mean_t.clone())
        self.register_buffer("o_std", agent.o_norm.std_t.clone())
        self.register_buffer("g_mean", agent.g_norm.mean_t.clone())
        self.register_buffer("g_std", agent.g_norm.std_t.clone())
        self.input_clip = float(agent.o_norm.input_clip)
        self.clip_range = float(agent.o_norm.clip_range)
        self.metadata_json = metadata_json

    def own(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        o = normalize(observation.to(torch.float32), self.o_mean, self.o_std, self.input_clip,
                      self.clip_range)
        g = normalize(desired_goal.to(torch.float32), self.g_mean, self.g_std, self.input_clip,
                      self.clip_range)
        return torch.tanh(self.body(torch.cat([o, g], dim=-1)))

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        return self.own(observation, desired_goal).clamp(-1.0, 1.0)


class _ComposedPolicy(_Policy):
    """Hybrid stage 2: the frozen stage-1 policy gives the first action entries."""

    def __init__(self, agent: DDPGBC, metadata_json: str, body_state: dict | None = None):
        super().__init__(agent, metadata_json, body_state)
        self.base = agent.base_policy
        self.base_obs_dim = int(agent.cfg.base_obs_dim)

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        base = self.base(observation[..., : self.base_obs_dim], desired_goal)
        return torch.cat([base, self.own(observation, desired_goal)], dim=-1).clamp(-1.0, 1.0)


def script_policy(agent: DDPGBC, metadata: dict,
                  body_state: dict | None = None) -> torch.jit.ScriptModule:
    """The agent's policy as TorchScript; ``body_state``: actor weights to export instead of the
    agent's own (``policy_average.WeightAverage.mean``)."""
    meta = json.dumps(metadata, sort_keys=True)
    kind = _ComposedPolicy if agent.base_policy is not None else _Policy
    return torch.jit.script(kind(agent, meta, body_state).eval())


def export_policy(agent: DDPGBC, metadata: dict, path: str | os.PathLike,
                  body_state: dict | None = None) -> None:
    """Write the TorchScript policy atomically (temporary file, then rename)."""
    scripted = script_policy(agent, metadata, body_state)
    buffer = io.BytesIO()
    torch.jit.save(scripted, buffer)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(buffer.getvalue())
    os.replace(tmp, path)


class PolicyLoadError(ValueError):
    """A policy file that cannot be used; the message is one line naming the file."""


def load_policy(path: str | os.PathLike) -> tuple[torch.jit.ScriptModule, dict]:
    """Load ``policy.pt``: (the TorchScript module on the CPU, its metadata dict).

    The one loader of exported policies (``scape-eval``, ``scape-deploy``): a missing file, a file
    that is not TorchScript, or one without a JSON ``metadata_json`` dict raises PolicyLoadError
    with a one-line message, never torch's own traceback.
    """
    path = Path(path)
    if not path.is_file():
        raise PolicyLoadError(f"policy {path}: no such file (train one with scape-train)")
    try:
        module = torch.jit.load(str(path), map_location="cpu")
    except Exception:  # noqa: BLE001 - torch raises RuntimeError, ValueError, pickle errors ...
        raise PolicyLoadError(f"policy {path} is not a TorchScript file (expected the policy.pt that "
                              "scape-train writes)") from None
    try:
        meta = json.loads(str(module.metadata_json))
    except (AttributeError, RuntimeError, ValueError):
        raise PolicyLoadError(f"policy {path} is TorchScript but not a SCAPE policy (no JSON metadata_json "
                              "attribute; expected the policy.pt that scape-train writes)") from None
    if not isinstance(meta, dict):
        raise PolicyLoadError(f"policy {path}: metadata_json is {type(meta).__name__}, not a JSON object")
    module.eval()
    return module, meta
