"""The imitation regulator's decision: when the policy is good enough to imitate itself.

The paper switches the cloning source from the demonstrations to the agent's own replay once the
overall success rate SR reaches SR_ref; the authors' code (``train_exp.py`` with 8 MPI workers)
tests the latest evaluation, averaged over the workers' 8 x 10 test episodes, before every gradient
step, and the switch is irreversible. Two rules:

- ``latest`` (the authors'): the latest evaluation's success rate >= SR_ref.
- ``wilson`` (the default): pool the most recent evaluations until they hold at least
  ``min_episodes`` test episodes (30: three evaluations of one worker, one of several); switch
  when the lower bound of the 95 % Wilson interval of the pooled overall success reaches SR_ref. With 10 test episodes an evaluation of 9 / 10
  is consistent with a true rate of 0.6, so one lucky evaluation cannot trip it; with 8 workers'
  80 test episodes one convincing evaluation still can.
- ``never`` (an option beyond the paper): the cloning half stays on the demonstrations.
"""
from __future__ import annotations

from scape.learner.rollout import wilson_interval

RULES = ("wilson", "latest", "never")


class ImitationRegulator:
    def __init__(self, sr_ref: float, rule: str = "wilson", min_episodes: int = 30):
        if rule not in RULES:
            raise ValueError(f"regulator rule must be one of {', '.join(RULES)}, got '{rule}'")
        self.sr_ref, self.rule, self.min_episodes = float(sr_ref), rule, int(min_episodes)
        self.history: list[tuple[int, int]] = []    # (overall successes, test episodes) per epoch

    def record(self, successes: int, episodes: int) -> None:
        """One evaluation's overall successes out of its test episodes."""
        self.history.append((int(successes), int(episodes)))

    def evidence(self) -> tuple[int, int]:
        """(successes, episodes) the decision rests on: the latest evaluation (``latest``), or the
        most recent evaluations pooled until they hold ``min_episodes`` episodes (``wilson``)."""
        if not self.history:
            return 0, 0
        if self.rule == "latest":
            return self.history[-1]
        successes = episodes = 0
        for s, n in reversed(self.history):
            successes, episodes = successes + s, episodes + n
            if episodes >= self.min_episodes:
                break
        return successes, episodes

    def reached(self) -> bool:
        """Whether the evidence says SR >= SR_ref."""
        successes, episodes = self.evidence()
        if episodes == 0 or self.rule == "never":
            return False
        if self.rule == "latest":
            return successes / episodes >= self.sr_ref
        return episodes >= self.min_episodes and \
            wilson_interval(successes, episodes)[0] >= self.sr_ref

    def describe(self) -> str:
        successes, episodes = self.evidence()
        if self.rule == "latest":
            return f"eval overall success {successes / max(episodes, 1):.2f} >= {self.sr_ref}"
        low, high = wilson_interval(successes, episodes)
        return (f"overall success {successes}/{episodes} over the latest evaluations, Wilson 95 % "
                f"[{low:.2f}, {high:.2f}], lower bound >= {self.sr_ref}")

    # -- checkpoint ------------------------------------------------------------------------
    def state_dict(self) -> list[list[int]]:
        return [list(h) for h in self.history]

    def load_state_dict(self, history: list) -> None:
        self.history = [(int(s), int(n)) for s, n in history]
