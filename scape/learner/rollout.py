"""Episodes and the paper's success metrics.

- task success    = ``is_success`` at the last step (kinematic goal reached)
- safety success  = fraction of the episode's steps with ``is_safe`` (ground-truth force below the
                    fragility threshold)
- overall success = ``is_success`` at the last step **and** ``is_safe`` at every step

The stiffness a policy holds is reported apart in free motion and in contact: a step is in
contact when the ground-truth force on the object (``info["force_true"]``) exceeds
``CONTACT_SHARE`` of the env's fragility threshold; k is in units of k_max.

Every episode runs the full T steps (the env never terminates; the time limit truncates) and all T
transitions are stored (the reference code drops the last one; keeping it loses nothing because
targets bootstrap without a terminal mask).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

CONTACT_SHARE = 0.01   # in contact: ground-truth force above 1 % of the fragility threshold
_SKIP_INFO = {"TimeLimit.truncated", "episode", "terminal_observation", "final_observation",
              "final_info"}


def _numeric(value) -> np.ndarray | None:
    try:
        arr = np.asarray(value, dtype=np.float32)
    except (TypeError, ValueError):
        return None
    return arr if arr.dtype.kind == "f" else None


def info_shapes(info: dict) -> dict:
    """Shapes of the numeric per-step info entries that the buffer keeps for compute_reward."""
    shapes = {}
    for key, value in info.items():
        if key in _SKIP_INFO or key.startswith("_"):
            continue
        arr = _numeric(value)
        if arr is not None:
            shapes[key] = arr.shape
    return shapes


class _KeyRecorder(dict):
    def __getitem__(self, key):
        self.used.add(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self.used.add(key)
        return super().get(key, default)


def reward_info_shapes(reward_fn, achieved_goal, desired_goal, info: dict) -> dict:
    """The numeric info entries that ``compute_reward`` reads (name -> per-step shape).

    Found by calling it once on a batch of one with a dict that records the keys read; only these
    entries are stored per transition and required of demonstrations.
    """
    shapes = info_shapes(info)
    probe = _KeyRecorder({k: np.asarray(info[k], np.float32).reshape((1,) + s)
                          for k, s in shapes.items()})
    probe.used = set()
    reward_fn(np.asarray(achieved_goal, np.float32)[None], np.asarray(desired_goal, np.float32)[None],
              probe)
    return {k: shapes[k] for k in sorted(probe.used) if k in shapes}


def _mean_abs(values: list) -> float:
    if not values:
        return float("nan")
    return float(np.mean(np.abs(np.asarray(values, np.float64))))


def contact_force(env) -> float:
    """The ground-truth force above which a step of ``env`` counts as in contact (N)."""
    threshold = getattr(env.unwrapped, "fragility_threshold", None)
    return CONTACT_SHARE * float(threshold) if threshold is not None else 0.0


def _stiffness_phases(k: list, k_max: list, force_true: list, contact: float, trace: bool) -> dict:
    """Mean k / k_max in free motion and in contact, the share of steps in contact, and with
    ``trace`` the per-step k / k_max and contact flags."""
    if not k or len(k_max) != len(k) or len(force_true) != len(k):
        return {"k_free": float("nan"), "k_contact": float("nan"), "contact_share": float("nan")}
    share = np.concatenate(k) / np.concatenate(k_max)
    touching = np.array([np.abs(f).max() for f in force_true]) > contact   # per step
    out = {"k_free": float(share[~touching].mean()) if (~touching).any() else float("nan"),
           "k_contact": float(share[touching].mean()) if touching.any() else float("nan"),
           "contact_share": float(touching.mean())}
    if trace:
        out["trace"] = {"k": share.round(4).tolist(), "contact": touching.astype(int).tolist()}
    return out


def run_episode(env, policy: Callable[[np.ndarray, np.ndarray], np.ndarray], T: int,
                seed: int | None = None, keys: dict | None = None,
                trace: bool = False) -> tuple[dict, dict]:
    """One episode with ``policy(observation, desired_goal) -> action``.

    Returns (episode arrays for the buffer, metrics). ``keys`` are the info entries to record
    (name -> shape); by default those of the first step. With ``trace`` the metrics hold the
    per-step k / k_max and contact flags (``metrics["trace"]``).
    """
    obs, _ = env.reset(seed=seed)
    o = [np.asarray(obs["observation"], np.float32)]
    ag = [np.asarray(obs["achieved_goal"], np.float32)]
    g, u = [], []
    infos: dict[str, list] = {}
    success = False
    safe_steps = 0
    force_est, force_true, k, k_lim, k_max = [], [], [], [], []
    for t in range(T):
        goal = np.asarray(obs["desired_goal"], np.float32)
        action = np.asarray(policy(o[-1], goal), np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        if keys is None:
            keys = info_shapes(info)
        for key, shape in keys.items():
            infos.setdefault(key, []).append(np.asarray(info[key], np.float32).reshape(shape))
        o.append(np.asarray(obs["observation"], np.float32))
        ag.append(np.asarray(obs["achieved_goal"], np.float32))
        g.append(goal)
        u.append(action)
        success = bool(info.get("is_success", False))
        safe_steps += bool(info.get("is_safe", True))
        for name, store in (("force_est", force_est), ("force_true", force_true), ("k", k),
                            ("k_lim", k_lim), ("k_max", k_max)):
            if name in info:
                store.append(np.asarray(info[name], np.float64).ravel())
        if (terminated or truncated) and t < T - 1:
            raise RuntimeError(f"the env ended the episode after {t + 1} of {T} steps")
    episode = {"observation": np.stack(o), "achieved_goal": np.stack(ag),
               "desired_goal": np.stack(g), "action": np.stack(u),
               "info": {key: np.stack(v) for key, v in infos.items()}}
    safety = safe_steps / T
    metrics = {"task_success": float(success), "safety_success": safety,
               "overall_success": float(success and safe_steps == T),
               "mean_force_est": _mean_abs(force_est), "mean_force_true": _mean_abs(force_true),
               "mean_k": float(np.mean(k)) if k else float("nan"),
               "mean_k_lim": float(np.mean(k_lim)) if k_lim else float("nan"),
               **_stiffness_phases(k, k_max, force_true, contact_force(env), trace)}
    return episode, metrics


def mean_metrics(rows: list[dict], prefix: str = "") -> dict:
    keys = [key for key in (rows[0] if rows else {}) if key != "trace"]
    out = {}
    for key in keys:
        out[prefix + key] = _nanmean([r[key] for r in rows])
    return out


def evaluation_summary(rows: list[dict], T: int) -> dict:
    """The final evaluation's figures from ``run_episode`` metrics of T-step episodes: task and
    overall success per episode, safety per step (its interval treats steps as independent), the
    share of episodes that broke the object (an unsafe step at least), each as (rate, Wilson 95 %
    interval), and the mean estimated and true force and k."""
    episodes = len(rows)
    task = sum(r["task_success"] for r in rows)
    overall = sum(r["overall_success"] for r in rows)
    safe_steps = sum(r["safety_success"] for r in rows) * T
    broken = sum(r["safety_success"] < 1.0 for r in rows)
    return {"episodes": episodes,
            "task": (task / episodes, wilson_interval(task, episodes)),
            "safety": (safe_steps / (episodes * T), wilson_interval(safe_steps, episodes * T)),
            "overall": (overall / episodes, wilson_interval(overall, episodes)),
            "broken": (broken / episodes, wilson_interval(broken, episodes)),
            "mean_force_true": float(np.nanmean([r["mean_force_true"] for r in rows])),
            "mean_force_est": float(np.nanmean([r["mean_force_est"] for r in rows])),
            "mean_k": float(np.nanmean([r["mean_k"] for r in rows])),
            **{name: _nanmean([r.get(name, float("nan")) for r in rows])
               for name in ("k_free", "k_contact", "contact_share")},
            "traces": [r["trace"] for r in rows if "trace" in r]}


def _nanmean(values: list[float]) -> float:
    array = np.asarray(values, np.float64)
    return float(np.nanmean(array)) if np.isfinite(array).any() else float("nan")


def wilson_interval(successes: float, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n <= 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))
