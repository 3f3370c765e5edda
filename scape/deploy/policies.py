"""The policies a deployment runs: an exported TorchScript policy (``policy.pt``) or a built-in
scripted one (``scripted:rotate`` / ``hold`` / ``stiff``), behind one call
``policy(observation, desired_goal) -> action`` and one loader that refuses a policy not made for
the robot."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from scape.tasks.nufingers import ROBOT_ENV_IDS
from scape.tasks.nufingers.env import ENV_ID
from scape.tasks.nufingers.observation import observation_size

OBS_DIM = observation_size(stiffness=True)


class ScriptedPolicy:
    """Small hand-written test policies (for tests and bring-up, not learned). Same call as an
    exported policy: ``policy(observation, desired_goal) -> action`` on the observation vector of
    ``scape.tasks.nufingers.observation``.

    ``rotate``: close in until both radial force estimates show a light squeeze (GRIP_LOW..GRIP_HIGH N),
    then turn the grasp towards the goal in proportion to the error, holding the squeeze; full
    stiffness. Its constants are tuned to the NuFingers model (goal within pi/16 with a peak contact
    force of about 2.5 N, below the 4.5 N fragility threshold). ``hold``: no change.
    ``stiff``: asks for ever more stiffness (the limits must hold it).
    """

    GRIP_LOW, GRIP_HIGH, GRIP_TURN = 0.8, 1.6, 0.5  # N of squeeze (radial force estimate)
    SQUEEZE, RELEASE, TURN_GAIN = -0.3, 0.2, 3.0

    def __init__(self, name: str):
        if name not in ("rotate", "hold", "stiff"):
            raise ValueError(f"unknown scripted policy {name!r} (rotate, hold, stiff)")
        self.name = name
        self.metadata = {"env_id": ENV_ID, "method": f"scripted:{name}", "obs_dim": OBS_DIM, "action_dim": 4,
                         "k_max": 1.0}

    def __call__(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        if self.name == "hold":
            return np.zeros(4)
        if self.name == "stiff":
            return np.array([-1.0, 0.0, 1.0, 1.0])
        k, k_lim = observation[13], observation[14]
        error = float(observation[6])  # phi_goal - phi
        squeeze = min(-10.0 * observation[7], -10.0 * observation[8])  # the weaker finger's squeeze, N
        a_l = self.SQUEEZE if squeeze < self.GRIP_LOW else (self.RELEASE if squeeze > self.GRIP_HIGH else 0.0)
        a_theta = float(np.clip(self.TURN_GAIN * error, -1.0, 1.0)) if squeeze >= self.GRIP_TURN else 0.0
        return np.array([a_l, a_theta, np.clip((1.0 - k) / 0.2, -1, 1), np.clip((1.0 - k_lim) / 0.2, -1, 1)])


class TorchPolicy:
    """An exported policy (``policy.pt``), read by ``scape.input_files.read_policy`` (the reader
    scape-eval uses too: every bad file is an InputFileError, a ValueError with a one-line
    message)."""

    def __init__(self, path: Path):
        import torch

        from scape.input_files import read_policy

        self.torch = torch
        self.module, self.metadata = read_policy(path)

    def __call__(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        t = self.torch
        with t.no_grad():
            out = self.module(t.as_tensor(observation, dtype=t.float32).unsqueeze(0),
                              t.as_tensor(goal, dtype=t.float32).unsqueeze(0))
        return out.squeeze(0).double().numpy()


def load_policy(spec: str):
    """A scripted policy, or a policy file made for the robot (checked before torch loads)."""
    from scape.input_files import read_policy_metadata

    if spec.startswith("scripted:"):
        return ScriptedPolicy(spec.split(":", 1)[1])
    meta = read_policy_metadata(spec)
    env_id = meta.get("env_id") or meta.get("env")
    if env_id not in ROBOT_ENV_IDS + ("nufingers", "NuFingers-v0"):
        raise ValueError(f"policy {spec}: trained for {env_id!r}, not for the robot "
                         f"({', '.join(ROBOT_ENV_IDS)})")
    return TorchPolicy(Path(spec))
