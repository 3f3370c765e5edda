"""The paper's conditions as presets (the tasks they run on are ``scape.tasks``).

| preset    | paper                           | control   | demos                  | Q-filter | regulator |
|-----------|---------------------------------|-----------|------------------------|----------|-----------|
| scape     | SCAPE, ablation (5)             | stiffness | augmented position     | yes      | yes       |
| position  | position-control baseline       | position  | position               | yes      | yes       |
| rl        | ablation (1): RL from scratch   | stiffness | none                   | -        | -         |
| il        | ablation (2): RL + IL           | stiffness | augmented position     | no       | no        |
| il-ir     | ablation (3): (2) + regulator   | stiffness | augmented position     | no       | yes       |
| il-qf     | ablation (4): (2) + Q-filter    | stiffness | augmented position     | yes      | no        |
| hybrid    | hybrid baseline                 | stage 1: `position` without the force penalty; stage 2: RL of the stiffness part on top of the frozen stage-1 policy, with the penalty |

Exploration follows the reference setup: Gaussian sigma 0.1 and 10 % random actions with
demonstrations, 0.2 and 30 % without.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace


@dataclass(frozen=True)
class Stage:
    control: str = "stiffness"          # "stiffness" | "position"
    demos: str | None = "augmented"     # "augmented" | "position" | None
    q_filter: bool = True
    regulator: bool = True
    force_penalty: bool = True
    frozen_base: bool = False           # hybrid stage 2: position part from the previous stage

    @property
    def uses_demos(self) -> bool:
        return self.demos is not None

    @property
    def noise_eps(self) -> float:
        return 0.1 if self.uses_demos else 0.2

    @property
    def random_eps(self) -> float:
        return 0.1 if self.uses_demos else 0.3

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(noise_eps=self.noise_eps, random_eps=self.random_eps)
        return d


@dataclass(frozen=True)
class Method:
    name: str
    stages: tuple[Stage, ...]
    description: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description,
                "stages": [s.to_dict() for s in self.stages]}


_SCAPE = Stage()
METHODS: dict[str, Method] = {
    "scape": Method("scape", (_SCAPE,), "SCAPE: augmented demos, Q-filter, imitation regulator"),
    "position": Method("position", (replace(_SCAPE, control="position", demos="position"),),
                       "position-control baseline: the same learner on position control"),
    "rl": Method("rl", (Stage(demos=None, q_filter=False, regulator=False),), "RL from scratch"),
    "il": Method("il", (replace(_SCAPE, q_filter=False, regulator=False),), "RL + IL (no Q-filter)"),
    "il-ir": Method("il-ir", (replace(_SCAPE, q_filter=False),), "RL + IL + imitation regulator"),
    "il-qf": Method("il-qf", (replace(_SCAPE, regulator=False),), "RL + IL + Q-filter"),
    "hybrid": Method("hybrid", (
        replace(_SCAPE, control="position", demos="position", force_penalty=False),
        Stage(demos=None, q_filter=False, regulator=False, frozen_base=True)),
        "stage 1 position IL+RL without force penalty, stage 2 RL of the stiffness on top"),
}
