"""The paper's conditions as presets, and the environments the learner knows.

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

from dataclasses import asdict, dataclass, field, replace
from typing import Callable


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


@dataclass
class EnvSpec:
    """How the learner makes an environment and its demonstrations.

    make(control, force_penalty, **env_kwargs) -> gymnasium env (TimeLimit-wrapped, goal-conditioned
    dict obs); env_kwargs go to the env's constructor (``scape-eval --video`` passes
    ``render_mode="rgb_array"``).
    make_demos(n, seed, path) writes n position-control demonstrations to ``path`` (.npz).
    """
    name: str
    gym_id: str
    sr_ref: float
    k_max: float
    make: Callable
    make_demos: Callable | None = None
    version: str = ""
    extra: dict = field(default_factory=dict)


def _nufingers_maker(gym_id: str):
    def make(control: str, force_penalty: bool = True, **env_kwargs):
        import gymnasium

        from scape.envs import register_envs

        register_envs()
        kwargs = {"control": control, "uncertainties": True}
        if not force_penalty:
            kwargs["force_weight"] = 0.0  # hybrid stage 1: no force term in the reward
        return gymnasium.make(gym_id, **{**kwargs, **env_kwargs})
    return make


def _nufingers_demo_maker(transmission: str):
    def make_demos(n: int, seed: int, path: str) -> None:
        from scape.learner.demo_data import generate_nufingers_demos

        generate_nufingers_demos(n=n, seed=seed, path=path, transmission=transmission)
    return make_demos


ENVS: dict[str, EnvSpec] = {
    "nufingers": EnvSpec("nufingers", "scape/NuFingers-v0", sr_ref=0.65, k_max=1.0,
                         make=_nufingers_maker("scape/NuFingers-v0"),
                         make_demos=_nufingers_demo_maker("series_spring"), version="v0",
                         extra={"transmission": "series_spring"}),
    # the same task on a stiff-servo transmission (the authors' simulation), for contrast
    "nufingers-stiff": EnvSpec("nufingers-stiff", "scape/NuFingersStiffServo-v0", sr_ref=0.65,
                               k_max=1.0, make=_nufingers_maker("scape/NuFingersStiffServo-v0"),
                               make_demos=_nufingers_demo_maker("stiff_servo"), version="v0",
                               extra={"transmission": "stiff_servo"}),
}
# The paper's SR_ref of the other tasks, for envs registered later under these names.
SR_REF = {"nufingers": 0.65, "block": 0.65, "chip": 0.85}


def register_env(spec: EnvSpec) -> None:
    ENVS[spec.name] = spec
