"""The sweep's progress: one line per trial, read from its run directory.

    block/scape_s0               training    epoch 12/50     env steps 12000    last eval overall 0.30
    block/position_s0            done        epoch 50/50     env steps 50000    final overall 0.02 [0.01, 0.07]

On a terminal the block of lines is redrawn in place; otherwise (a log file, CI) a trial's line
is printed again only when it changed.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from scape.run_dir import RunDirError
from scape.sweep.trials import Trial, TrialState, trial_state


def trial_line(trial: Trial, state: TrialState, activity: str) -> str:
    """activity: queued, training, evaluating, done, skipped, interrupted or "failed: DETAIL"."""
    activity, _, detail = activity.partition(": ")
    epochs = f"{state.epoch}/{state.epochs}" if state.epochs else f"{state.epoch}"
    text = f"{trial.name:<28} {activity:<11} epoch {epochs:<9} env steps {state.env_steps:<8}"
    if detail:
        text += f" {detail}"
    elif state.evaluated:
        text += f" final overall {state.evaluated}"
    elif state.last_overall is not None:
        text += f" last eval overall {state.last_overall:.2f}"
    return text.rstrip()


class ProgressBoard:
    def __init__(self, out: Path, trials: list[Trial], stream: TextIO | None = None):
        self.out, self.trials = out, trials
        self.stream = stream if stream is not None else sys.stdout
        self.tty = self.stream.isatty()
        self.shown: dict[Trial, str] = {}
        self.states: dict[Trial, TrialState] = {}   # the last state read of each trial
        self.drawn = 0

    def lines(self, activity: dict[Trial, str]) -> list[str]:
        lines = []
        for t in self.trials:
            try:
                state = self.states[t] = trial_state(t.run_dir(self.out))
            except RunDirError:     # a file its trainer is rewriting at this moment
                state = self.states.get(t, TrialState("partial"))
            act = activity[t]
            if act == "training" and state.epochs and state.epoch >= state.epochs:
                act = "evaluating"
            lines.append(trial_line(t, state, act))
        return lines

    def update(self, activity: dict[Trial, str]) -> None:
        lines = self.lines(activity)
        if self.tty:
            if self.drawn:
                self.stream.write(f"\x1b[{self.drawn}F")
            for line in lines:
                self.stream.write("\x1b[2K" + line + "\n")
            self.drawn = len(lines)
        else:
            for t, line in zip(self.trials, lines):
                if self.shown.get(t) != line:
                    self.stream.write(line + "\n")
            self.shown = dict(zip(self.trials, lines))
        self.stream.flush()
