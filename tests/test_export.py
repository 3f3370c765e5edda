"""The TorchScript policy reproduces the trainer's actor in a process that imports only torch."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import torch

from scape.learner.ddpg_bc import AgentConfig, DDPGBC
from scape.learner.export import export_policy, load_policy

CHILD = r"""
import json, sys
import torch
m = torch.jit.load(sys.argv[1])
data = torch.load(sys.argv[2])
meta = json.loads(m.metadata_json)
batched = m(data["o"], data["g"])
single = torch.stack([m(o, g) for o, g in zip(data["o"], data["g"])])
torch.testing.assert_close(batched, data["expected"], rtol=0, atol=1e-6)
torch.testing.assert_close(single, data["expected"], rtol=0, atol=1e-6)
assert batched.abs().max() <= 1.0
assert not any(name.split(".")[0] == "scape" for name in sys.modules)
print(json.dumps({"ok": True, "obs_dim": meta["obs_dim"], "env_id": meta["env_id"]}))
"""


def test_exported_policy_reproduces_the_actor_in_a_fresh_process(tmp_path):
    torch.manual_seed(0)
    agent = DDPGBC(AgentConfig(obs_dim=15, goal_dim=1, action_dim=4, T=75))
    rng = np.random.default_rng(0)
    agent.o_norm.update(rng.normal(2.0, 3.0, size=(500, 15)))
    agent.g_norm.update(rng.normal(0.5, 0.2, size=(500, 1)))
    o = torch.tensor(rng.normal(2.0, 30.0, size=(32, 15)), dtype=torch.float32)
    o[0, 0] = 1e4                                     # exercises the input clipping
    g = torch.tensor(rng.normal(0.5, 0.2, size=(32, 1)), dtype=torch.float32)
    expected = agent.policy(o, g)
    meta = {"env": "nufingers", "env_id": "scape/NuFingers-v0", "env_version": "v0",
            "control": "stiffness", "method": "scape", "obs_dim": 15, "goal_dim": 1,
            "action_dim": 4, "k_max": 1.0}
    path = tmp_path / "policy.pt"
    export_policy(agent, meta, path)
    torch.save({"o": o, "g": g, "expected": expected}, tmp_path / "data.pt")
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), str(tmp_path / "data.pt")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {
        "ok": True, "obs_dim": 15, "env_id": "scape/NuFingers-v0"}
    module, loaded = load_policy(path)
    assert loaded == meta
    # the acting path of the trainer agrees too
    a = agent.act(o[3].numpy(), g[3].numpy(), rng)
    np.testing.assert_allclose(module(o[3], g[3]).numpy(), a, atol=1e-6)
