"""How closely a run's kept actors reproduce the demonstrations they cloned, on the
demonstrations' own states: mean |pi(s) - a_demo| per action entry, one row per epoch.

    python analysis/demo_fit.py RUN --epochs 1 10 15 20

For runs trained with ``--save-every 1``; the demonstration file is the run's (``config.json``'s
``demos``), stiffness-control demonstrations (the held or found stiffness), so their actions
are the policy's own layout.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--epochs", nargs="+", type=int, required=True)
    args = parser.parse_args()
    demos = np.load(json.loads((args.run / "config.json").read_text())["train"]["demos"])
    horizon = demos["actions"].shape[1]
    obs = torch.tensor(demos["obs"][:, :horizon], dtype=torch.float32).flatten(0, 1)
    goal = torch.tensor(demos["desired_goal"][:, :horizon], dtype=torch.float32).flatten(0, 1)
    actions = demos["actions"].reshape(-1, demos["actions"].shape[-1])
    names = json.loads(str(demos["metadata"])).get("action_names") or [
        f"a[{i}]" for i in range(actions.shape[1])]
    print("| epoch | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for epoch in args.epochs:
        policy = torch.jit.load(str(args.run / f"policy_epoch{epoch}.pt"))
        with torch.no_grad():
            error = np.abs(policy(obs, goal).numpy() - actions).mean(axis=0)
        print(f"| {epoch} | " + " | ".join(f"{e:.3f}" for e in error) + " |")


if __name__ == "__main__":
    main()
