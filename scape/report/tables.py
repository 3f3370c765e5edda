"""Result tables (markdown) from run directories; nothing in them is typed by hand.

One row per run: the final evaluation (``scape-eval``, Wilson 95 % intervals), the training
curve's summary from metrics.csv (per-epoch evaluation of ``test_episodes`` episodes, exploration
safety per epoch) and the run's budget (env steps, wall time). Runs still training show their last
epoch and "-" for the final evaluation. The columns:

| column | from |
|---|---|
| env steps, wall s | metrics.csv, last epoch |
| task / safety / overall (N ep.) | the final evaluation (eval.json or eval100.txt), rate [Wilson 95 %] |
| broken (N ep.) | the final evaluation: share of episodes with an unsafe step, rate [Wilson 95 %] |
| F_true N, k (N ep.) | the final evaluation: mean ground-truth force, mean k |
| k/k_max free, contact (N ep.) | the final evaluation: mean k / k_max in free motion and in contact (ground-truth force above 1 % of the fragility threshold) |
| last epoch overall | metrics.csv: the last epoch's evaluation |
| overall, last 5 epochs | mean of the last 5 epochs' evaluations |
| first overall >= X | env steps at the first epoch whose evaluation reached X (default 0.9) |
| min exploration safety (all / epochs 4+) | lowest per-epoch exploration safety, all epochs / from epoch 4 |
| F_est N, F_true N, k | metrics.csv, the last epoch's evaluation |
| regulator | the imitation regulator's source at the last epoch, and the epoch it switched to self-imitation |
| env options | the run's ``--env-kwargs`` (config.json); "-" for the env's defaults |
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from scape.run_dir import (EvalResult, method_label, metric_columns, read_config, read_eval,
                            read_metrics)
from scape.tasks.env_options import describe_env_kwargs

SETTLED_FROM_EPOCH = 4     # exploration safety "epochs 4+": after the first, demo-driven epochs
LAST_EPOCHS = 5
TABLE_METRICS = ("env_steps", "wall_time_s", "eval_overall_success", "explore_safety_success",
                 "mean_force_est", "mean_force_true", "mean_k")


@dataclass(frozen=True)
class RunSummary:
    run: Path
    env: str
    method: str                   # as the table names it (run_dir.method_label)
    preset: str                   # the scape-train --method, for the table's order
    seed: int
    test_episodes: int            # per epoch, all workers together
    metrics: dict[str, list[float]]
    regulator: str
    result: EvalResult | None
    switch_epoch: int | None = None   # first epoch that cloned from the agent's own replay
    env_options: str = ""             # the run's --env-kwargs, "key=value ..."


def summarize(run: Path) -> RunSummary | None:
    """The run's summary; None when it has not finished an epoch yet."""
    rows = read_metrics(run)
    if not rows:
        return None
    cfg = read_config(run)
    # a column the run does not log (e.g. a peer learner's exploration figures) reads as NaN: "-"
    metrics = {**{c: [math.nan] * len(rows) for c in TABLE_METRICS}, **metric_columns(rows)}
    switched = [int(r["epoch"]) for r in rows if r.get("regulator_source") == "replay"]
    return RunSummary(run, str(cfg.get("env", "?")), method_label(cfg), str(cfg.get("method", "?")),
                      int(cfg.get("seed", 0)),
                      int(cfg.get("test_episodes", 10)) * int(cfg.get("workers", 1)),  # per epoch
                      metrics, rows[-1].get("regulator_source", ""), read_eval(run),
                      switched[0] if switched else None,
                      describe_env_kwargs(cfg.get("env_kwargs") or {}))


def _num(value: float) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def _share(value: float) -> str:
    return f"{value:.2f}" if value is not None and math.isfinite(value) else "-"


def _first_reaching(s: RunSummary, threshold: float) -> str:
    for steps, overall in zip(s.metrics["env_steps"], s.metrics["eval_overall_success"]):
        if overall >= threshold:
            return f"{steps:.0f}"
    return "never"


def _min(values: list[float]) -> str:
    finite = [v for v in values if math.isfinite(v)]
    return f"{min(finite):.2f}" if finite else "-"


def _episodes(values: set) -> str:
    return "/".join(str(v) for v in sorted(values)) if values else "?"


def _regulator(s: RunSummary) -> str:
    if s.switch_epoch is not None:
        return f"replay (from epoch {s.switch_epoch})"
    return s.regulator or "-"


def method_order(method: str) -> int:
    from scape.learner.presets import METHODS

    names = list(METHODS)
    return names.index(method) if method in names else len(names)


def table(summaries: list[RunSummary], threshold: float = 0.9) -> str:
    """The markdown table of these runs, sorted by method (the presets' order) and seed."""
    runs = sorted(summaries, key=lambda s: (method_order(s.preset), s.method, s.env_options,
                                            s.seed, str(s.run)))
    n_eval = _episodes({s.result.episodes for s in runs if s.result and s.result.episodes})
    n_test = _episodes({s.test_episodes for s in runs})
    header = ["method", "env options", "seed", "env steps", "wall s", f"task ({n_eval} ep.)",
              f"safety ({n_eval} ep.)", f"overall ({n_eval} ep.)", f"broken ({n_eval} ep.)",
              f"F_true N ({n_eval} ep.)",
              f"k ({n_eval} ep.)", f"k/k_max free ({n_eval} ep.)",
              f"k/k_max contact ({n_eval} ep.)", f"last epoch overall ({n_test} ep.)",
              f"overall, last {LAST_EPOCHS} epochs", f"first overall >= {threshold:g} (env steps)",
              "min exploration safety", f"min exploration safety (epochs {SETTLED_FROM_EPOCH}+)",
              "F_est N", "F_true N", "k", "regulator"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for s in runs:
        m, r = s.metrics, s.result
        last5 = [v for v in m["eval_overall_success"][-LAST_EPOCHS:] if math.isfinite(v)]
        cells = [s.method, s.env_options or "-", str(s.seed), f"{m['env_steps'][-1]:.0f}", f"{m['wall_time_s'][-1]:.0f}",
                 *((str(r.task), str(r.safety), str(r.overall), str(r.broken or "-"),
                    _num(r.mean_force_true), _num(r.mean_k), _share(r.k_free),
                    _share(r.k_contact)) if r else ("-",) * 8),
                 f"{m['eval_overall_success'][-1]:.2f}",
                 f"{sum(last5) / len(last5):.2f}" if last5 else "-",
                 _first_reaching(s, threshold),
                 _min(m["explore_safety_success"]),
                 _min(m["explore_safety_success"][SETTLED_FROM_EPOCH - 1:]),
                 _num(m["mean_force_est"][-1]), _num(m["mean_force_true"][-1]),
                 _num(m["mean_k"][-1]), _regulator(s)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
