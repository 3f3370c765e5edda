"""One policy from the actors of a run's last epochs: the mean of their actions.

    python analysis/ensemble_policy.py RUN --fraction 0.4 --out RUN/policy_ensemble.pt
    scape-eval --policy RUN/policy_ensemble.pt --episodes 100 --json RUN/eval_ensemble.json

For runs trained with ``--save-every 1``. The actors of the last ceil(F x epochs) epochs (each
``policy_epochE.pt`` with its own normaliser) act on the same observation and the exported policy
returns the mean of their actions, a TorchScript file with the last actor's metadata that
``scape-eval`` and ``scape-deploy`` load as any other. Unlike ``--policy-average`` (the mean of
the weights) it averages behaviour: an action the actors agree on is kept, one of a single actor
is diluted.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import torch
from torch import nn


class ActionMean(nn.Module):
    metadata_json: str

    def __init__(self, members, metadata_json: str):
        super().__init__()
        self.members = nn.ModuleList(members)
        self.metadata_json = metadata_json

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        actions = []
        for member in self.members:
            actions.append(member(observation, desired_goal))
        return torch.stack(actions).mean(dim=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--fraction", type=float, default=0.4)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    with open(args.run / "metrics.csv", newline="") as f:
        epochs = len(list(csv.DictReader(f)))
    first = epochs - math.ceil(args.fraction * epochs) + 1
    paths = [args.run / f"policy_epoch{e}.pt" for e in range(first, epochs + 1)]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        sys.exit(f"ensemble_policy: {args.run} lacks {missing[0]} (train with --save-every 1)")
    members = [torch.jit.load(str(p)) for p in paths]
    scripted = torch.jit.script(ActionMean(members, str(members[-1].metadata_json)).eval())
    torch.jit.save(scripted, str(args.out))
    print(f"{args.out}: the mean action of the actors of epochs {first}-{epochs}")


if __name__ == "__main__":
    main()
