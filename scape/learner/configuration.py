"""The toolkit's default method, resolved in one place for scape-train, scape-sweep and the report.

One configuration trains every task: a task supplies facts (its env, demonstrator, k_max, SR_ref,
budget), never learner or demonstration options. ``TrainConfig``'s own field defaults are the
paper's method as written (DDPG, the imitation regulator, the last actor exported, the paper's
augmentation at k = k_max of 25 demonstrations recorded without the uncertainties, the Q-filter
without a margin);
:data:`TOOLKIT_DEFAULTS` are where the toolkit's default departs from it (docs/learner.md, "The
default method"; what each measured on the three tasks: docs/results.md). ``scape-train --paper`` trains the paper's method.
"""
from __future__ import annotations

from typing import Any

from scape.learner.presets import Method
from scape.learner.trainer import TrainConfig, method_options_fit

TOOLKIT_DEFAULTS: dict[str, Any] = {
    "find_demo_stiffness": True,     # demos: the script at the stiffness the ladder's search finds
    "demo_uncertainties": True,      # ... recorded in the perturbed env the policy learns in
    "n_demos": 100,                  # demonstration episodes cloned
    "filter_margin": "td-error",     # the Q-filter tolerates the critic's TD error
    "algorithm": "td3",
    "regulator": "never",            # keep cloning the demonstrations
}


def method_defaults(method: Method, given: dict[str, Any] | None = None,
                    paper: bool = False) -> dict[str, Any]:
    """The defaults (TrainConfig fields) of the options the user did not ``give``: none with
    ``paper``, else those of :data:`TOOLKIT_DEFAULTS` that apply to ``method`` beside the given
    options (no ladder for position control, no "regulator never" beside a self-imitation
    option, ...). Where the given options are refused anyway, a default is kept where it fits
    the method alone, so that the error named is the user's option, not a default's."""
    if paper:
        return {}
    given = {k: v for k, v in (given or {}).items() if k not in ("env", "method")}
    beside = given if method_options_fit(TrainConfig(**given), method) else {}
    return {name: value for name, value in TOOLKIT_DEFAULTS.items()
            if name not in given
            and method_options_fit(TrainConfig(**{**beside, name: value}), method)}


def resolve_train_config(given: dict[str, Any], paper: bool = False) -> dict[str, Any]:
    """The TrainConfig fields of a new run from the options the user gave (TrainConfig fields):
    the given ones, and the defaults of its method where it did not give them. An unknown method
    gets no defaults (the Trainer names it)."""
    from scape.learner.presets import METHODS

    method = METHODS.get(given.get("method", TrainConfig().method))
    defaults = {} if method is None else method_defaults(method, given, paper)
    return {**defaults, **given}
