"""Reading a run directory written by ``scape-train`` (and ``scape-eval --json``).

A run directory holds ``config.json`` (the run's ``TrainConfig`` under ``"train"``),
``metrics.csv`` (one row per epoch), ``checkpoint.pt``, ``policy.pt`` and, once evaluated, the final
evaluation: ``eval.json`` (machine-readable, ``scape-eval --json``) beside ``eval.txt`` (what
``scape-eval`` printed). Runs evaluated before ``--json`` existed keep only the printed text as
``eval100.txt``; it is parsed as well. ``scape-plot``, ``scape-report``, ``scape-sweep``,
``scape-eval --json`` and ``scape-train --resume`` read runs only through this module, which reads
each file through ``scape.input_files``: a file that is not what its name says is a RunDirError.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from scape.input_files import (InputFileError, check_format, read_csv_rows, read_json_object,
                               read_text, require_keys)

EVAL_JSON = "eval.json"
EVAL_TEXT = "eval.txt"
LEGACY_EVAL_TEXT = "eval100.txt"
EVAL_FORMAT = "scape-eval-1"
CONFIG_JSON = "config.json"
METRICS_CSV = "metrics.csv"
# The columns every metrics.csv of scape-train has had; the others may be missing in older runs.
METRICS_REQUIRED = ("epoch", "env_steps", "eval_overall_success")
_RATES = ("task", "safety", "overall")


class RunDirError(InputFileError):
    """A folder that is not (or not yet) a readable run directory, or one of its files that is
    not what its name says: one-line message."""


@dataclass(frozen=True)
class Rate:
    """A success rate with its Wilson 95 % interval."""

    rate: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.rate:.2f} [{self.low:.2f}, {self.high:.2f}]"


@dataclass(frozen=True)
class EvalResult:
    """The final evaluation of a run (``scape-eval``)."""

    episodes: int | None          # None: not stated (legacy text)
    task: Rate
    safety: Rate
    overall: Rate
    mean_force_true: float
    mean_k: float
    env_steps: int | None = None  # the run's env steps when it was evaluated (None: not recorded)
    broken: Rate | None = None    # share of episodes with an unsafe step (None: not recorded)
    k_free: float = float("nan")     # mean k / k_max in free motion (NaN: not recorded)
    k_contact: float = float("nan")  # ... and in contact (scape.learner.rollout.CONTACT_SHARE)
    traces: tuple = ()               # per-step {"k": k / k_max, "contact": 0/1} of some episodes


def is_run_dir(path: Path) -> bool:
    return (path / "config.json").is_file()


def find_runs(paths: list[Path]) -> list[Path]:
    """Run directories among ``paths``: each path is a run directory or a folder searched
    (recursively) for them; sorted, without duplicates."""
    found: set[Path] = set()
    for path in paths:
        if not path.is_dir():
            raise RunDirError(f"{path} is not a directory")
        if is_run_dir(path):
            found.add(path)
        else:
            found.update(cfg.parent for cfg in path.rglob("config.json"))
    return sorted(found)


def method_label(train: dict) -> str:
    """The run's method as tables and plots name it: the preset, with what differs from the
    paper's: the actor-critic where it is not DDPG, demonstrations recorded at a held stiffness
    or with the uncertainties on (``scape-demos --uncertainties``),
    the method options of scape-train (``scape (td3)``, ``scape (demos at k = 0.004 k_max)``,
    ``scape (no stiffness cloning)``). The env options have a column of their own."""
    from scape.demos.schema import PAPER_DEMOS

    method = str(train.get("method", "?"))
    notes = []
    if train.get("algorithm", "ddpg") != "ddpg":
        notes.append(str(train["algorithm"]))
    demos = _demo_metadata(train.get("demos"))
    held = float(train.get("demo_stiffness") or 0.0) or float(demos.get("held_stiffness") or 0.0)
    if train.get("find_demo_stiffness") or "stiffness_search" in demos:
        notes.append(f"demos at the found k = {held:.3g} k_max" if held else "demos at a found k")
    elif held:
        notes.append(f"demos at k = {held:g} k_max")
    if demos.get("stiffness_exploration"):
        notes.append("demos exploring the stiffness")
    uncertain = demos.get("uncertainties")
    if any(uncertain.values()) if isinstance(uncertain, dict) else bool(uncertain):
        notes.append("demos with uncertainties")
    if int(train.get("demo_rungs") or 1) > 1:
        notes.append(f"demos replayed at {int(train['demo_rungs'])} stiffnesses")
    if train.get("filter_scope", "action") != "action":
        notes.append(f"Q-filter per {'part' if train['filter_scope'] == 'parts' else train['filter_scope']}")
    if train.get("clone_stiffness", True) is False:
        notes.append("no stiffness cloning")
    if train.get("regulator") == "never":
        notes.append("regulator never switches")
    if train.get("filter_critic", "first") != "first":
        notes.append(f"Q-filter on the {train['filter_critic']} critic")
    if train.get("filter_margin", "none") != "none":
        notes.append(f"Q-filter margin: {train['filter_margin']}")
    if int(train.get("pretrain_steps") or 0) > 0:
        notes.append(f"pre-trained {int(train['pretrain_steps'])} steps")
    if int(train.get("n_demos") or PAPER_DEMOS) != PAPER_DEMOS:
        notes.append(f"{int(train['n_demos'])} demos")
    if int(train.get("batch_size") or 256) != 256:
        notes.append(f"batch {int(train['batch_size'])}")
    if train.get("self_imitation", "replay") != "replay":
        notes.append(f"self-imitation from {train['self_imitation']} episodes")
    if float(train.get("stiffness_noise") or 0.0) > 0.0:
        notes.append(f"stiffness noise {float(train['stiffness_noise']):g}")
    if train.get("random_eps") is not None:
        notes.append(f"random actions {float(train['random_eps']):g}")
    if int(train.get("replay_k", 4)) != 4:
        notes.append(f"HER k = {int(train['replay_k'])}" if int(train["replay_k"]) else "no HER")
    if train.get("q_term", "fixed") != "fixed":
        notes.append(f"Q term {train['q_term']}")
    if float(train.get("policy_average") or 0.0) > 0.0:
        notes.append(f"policy averaged over the last {float(train['policy_average']):.0%}")
    return f"{method} ({', '.join(notes)})" if notes else method


def _demo_metadata(path: str | None) -> dict:
    """The metadata of the run's demonstration file; {} for a file no longer there."""
    from scape.demos.schema import read_demo_metadata

    if not path or not Path(path).is_file():
        return {}
    try:
        return read_demo_metadata(path)
    except ValueError:
        return {}


def read_config(run: Path) -> dict:
    """The run's ``TrainConfig`` as stored (the ``"train"`` part of config.json)."""
    path = run / CONFIG_JSON
    if not path.is_file():
        raise RunDirError(f"{run} has no config.json (is it a scape-train run directory?)")
    what = "a scape-train config.json"
    try:
        stored = read_json_object(path, what)
        require_keys(path, stored, ("train",), what)
        train = stored["train"]
        if not isinstance(train, dict):
            raise RunDirError(f"{path} is not {what} ('train' is not an object)")
        require_keys(path, train, ("env", "method", "seed"), what)
    except RunDirError:
        raise
    except InputFileError as error:
        raise RunDirError(str(error)) from None
    return train


def read_metrics(run: Path) -> list[dict[str, str]]:
    """The rows of metrics.csv as written (strings); empty when training has not finished an
    epoch (no metrics.csv yet)."""
    path = run / METRICS_CSV
    if not path.exists():
        return []
    try:
        rows = read_csv_rows(path, "a scape-train metrics.csv", METRICS_REQUIRED)
    except InputFileError as error:
        raise RunDirError(str(error)) from None
    for i, row in enumerate(rows):
        try:
            int(row["epoch"]), int(row["env_steps"])
        except ValueError:
            raise RunDirError(f"{path} line {i + 2} is damaged (epoch {row['epoch']!r}, env_steps "
                              f"{row['env_steps']!r} are not whole numbers)") from None
    return rows


def metric_columns(rows: list[dict[str, str]]) -> dict[str, list[float]]:
    """Columns of metrics rows as floats (NaN where a value is not a number)."""
    cols: dict[str, list[float]] = {}
    for key in (rows[0] if rows else {}):
        values = []
        for r in rows:
            try:
                values.append(float(r[key]))
            except (TypeError, ValueError):
                values.append(float("nan"))
        cols[key] = values
    return cols


def eval_to_json(result: dict, env_steps: int | None = None) -> dict:
    """The machine-readable form of ``scape.cli.evaluate.evaluate``'s result."""
    def rate(name: str) -> dict:
        value, (low, high) = result[name]
        return {"rate": float(value), "low": float(low), "high": float(high)}

    meta = result.get("meta", {})
    return {"format": EVAL_FORMAT, "episodes": int(result["episodes"]),
            "seed": result.get("seed"), "env": meta.get("env"), "method": meta.get("method"),
            "task": rate("task"), "safety": rate("safety"), "overall": rate("overall"),
            **({"broken": rate("broken")} if "broken" in result else {}),
            "mean_force_true": result["mean_force_true"], "mean_force_est": result["mean_force_est"],
            "mean_k": result["mean_k"], "env_steps": env_steps,
            **{name: result[name] for name in ("k_free", "k_contact", "contact_share", "traces")
               if name in result}}


_RATE = re.compile(r"^\s*(task|safety|overall)\s+success\s+([\d.]+)\s+95% CI \[([\d.]+), ([\d.]+)\]")
_EPISODES = re.compile(r"; (\d+) episodes\s*$")
_MEANS = re.compile(r"mean ground-truth force ([-\d.eE+naif]+), mean k ([-\d.eE+naif]+)")


def _parse_eval_text(text: str) -> EvalResult | None:
    rates: dict[str, Rate] = {}
    episodes = None
    force = k = float("nan")
    for line in text.splitlines():
        if (m := _RATE.match(line)):
            rates[m[1]] = Rate(float(m[2]), float(m[3]), float(m[4]))
        elif (m := _EPISODES.search(line)):
            episodes = int(m[1])
        elif (m := _MEANS.search(line)):
            force, k = float(m[1]), float(m[2])
    if set(rates) != {"task", "safety", "overall"}:
        return None
    return EvalResult(episodes, rates["task"], rates["safety"], rates["overall"], force, k)


def _float(value) -> float:
    """A stored number; NaN for one not stored (JSON null, absent)."""
    return float("nan") if value is None else float(value)


def read_eval_json(path: Path) -> EvalResult:
    """A ``scape-eval --json`` file."""
    what = "a scape-eval --json file"
    try:
        d = read_json_object(path, what)
        require_keys(path, d, ("format",), what)
        check_format(path, d["format"], EVAL_FORMAT, what)
        require_keys(path, d, ("episodes", "mean_force_true", "mean_k", *_RATES), what)
        rate = {n: Rate(float(d[n]["rate"]), float(d[n]["low"]), float(d[n]["high"]))
                for n in (*_RATES, "broken") if n in d}
        env_steps = d.get("env_steps")
        return EvalResult(int(d["episodes"]), rate["task"], rate["safety"], rate["overall"],
                          float(d["mean_force_true"]), float(d["mean_k"]),
                          None if env_steps is None else int(env_steps), rate.get("broken"),
                          _float(d.get("k_free")), _float(d.get("k_contact")),
                          tuple(d.get("traces") or ()))
    except InputFileError as error:
        raise RunDirError(str(error)) from None
    except (ValueError, KeyError, TypeError):
        raise RunDirError(f"{path} is damaged (a rate or count of {what} is missing or not a "
                          "number)") from None


def read_eval(run: Path) -> EvalResult | None:
    """The run's final evaluation: eval.json, else the printed text of an older evaluation
    (eval100.txt); None when the run has not been evaluated."""
    path = run / EVAL_JSON
    if path.exists():
        return read_eval_json(path)
    legacy = run / LEGACY_EVAL_TEXT
    if legacy.exists():
        try:
            result = _parse_eval_text(read_text(legacy, "the text scape-eval prints"))
        except InputFileError as error:
            raise RunDirError(str(error)) from None
        if result is None:
            raise RunDirError(f"{legacy} is not the text scape-eval prints (no task, safety and "
                              "overall success lines)")
        return result
    return None
