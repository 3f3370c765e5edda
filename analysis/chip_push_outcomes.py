"""How the scripted Chip push (the authors' demonstration script), or a trained policy, ends,
episode by episode.

    python analysis/chip_push_outcomes.py [--episodes 40] [--seed 0] [--uncertainties [--no-kick]]
                                          [--stiffness K]
    python analysis/chip_push_outcomes.py --policy RUN/policy.pt [--episodes 40] [--seed 10000]

Runs ``ChipDemoScript`` on ``scape/Chip-v0`` (position control, uncertainties off as in the
authors' demos, unless ``--uncertainties``: the paper's set, position noise, velocity kick and
control failure; with ``--no-kick`` the authors' code's set, without the kick; ``--stiffness K``
holds the wrist at k = K k_max in stiffness control instead) from reset(seed), reset(seed + 1), ...
and sorts every episode into one outcome. With ``--policy`` the greedy policy acts instead, in the
env it was trained in (its control mode and env options), uncertainties on as in ``scape-eval``,
whose episode seeds start at 10000:

  success     the chip ends within the goal distance;
  fell off    the chip ends below the incline's surface (on the floor);
  lifted      the chip rose more than 2 cm above its resting height on the incline at some step;
  not engaged the chip never moved 1 cm from where it started (the push never began);
  missed      the chip moved and ends on the incline, away from the goal.

Prints the count of each, how many of those never broke the chip (peak filtered touch force below
the env's 200 N), the median peak force, the median distance the chip ended nearer the goal than
it started, the share of steps that turned the wrist away from the incline (a2 < 0; the script
never does), and, for "not engaged", how close the fingertip came.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from typing import Callable

import gymnasium as gym
import numpy as np

import scape  # noqa: F401
from scape.tasks.chip import model as chip_model
from scape.tasks.chip.demos import ChipDemoScript
from scape.tasks.chip.env import FRAGILITY_THRESHOLD
from trained_policy import EVAL_SEED, PolicyEnvError, policy_env

LIFT = 0.02   # m above the resting height
MOVED = 0.01  # m from the chip's start: engaged
HORIZON = 50


Actor = Callable[[dict, dict], np.ndarray]


def scripted_actor(stiffness: float | None) -> Callable[[], Actor]:
    """A fresh scripted push per episode; with ``stiffness``, k is driven to that level in the
    first steps and then held (k_lim stays at k_max)."""
    def start() -> Actor:
        act = ChipDemoScript().start()

        def actor(obs: dict, info: dict) -> np.ndarray:
            action = act(obs, info)
            if stiffness is None:
                return action
            a_k = (stiffness - info["k"] / info["k_max"]) / 0.2
            return np.append(action, [np.clip(a_k, -1, 1), 0.0])
        return actor
    return start


# (peak touch force N, closest approach m, progress m, share of steps with a2 < 0)
Episode = tuple[float, float, float, float]


def episode_outcome(env: gym.Env, seed: int, act: Actor) -> tuple[str, Episode]:
    """The outcome of one episode and its :data:`Episode` figures."""
    u = env.unwrapped
    obs, info = env.reset(seed=seed)
    start = np.array(info["object_position"])
    rest = chip_model.incline_height(u.model, u.data, start)
    lifted, peak, closest, moved, away = False, 0.0, np.inf, 0.0, 0
    for t in range(HORIZON):
        closest = min(closest, float(np.linalg.norm(obs["observation"][3:6])))
        action = act(obs, info)
        away += action[2] < 0
        obs, _, _, _, info = env.step(action)
        height = chip_model.incline_height(u.model, u.data, info["object_position"])
        lifted |= height - rest > LIFT
        peak = max(peak, info["force_true_peak"])
        moved = max(moved, float(np.linalg.norm(info["object_position"] - start)))
    end = np.array(info["object_position"])
    progress = float(np.linalg.norm(u.goal - start) - np.linalg.norm(u.goal - end))
    if info["is_success"]:
        outcome = "success"
    elif chip_model.incline_height(u.model, u.data, end) < -0.05:
        outcome = "fell off"
    elif lifted:
        outcome = "lifted"
    elif moved < MOVED:
        outcome = "not engaged"
    else:
        outcome = "missed"
    return outcome, (peak, closest, progress, away / HORIZON)


def push_outcomes(episodes: int, seed: int = 0, uncertainties: bool | dict[str, bool] = False,
                  stiffness: float | None = None) -> dict[str, list[Episode]]:
    """outcome -> its :data:`Episode` figures, of ``episodes`` scripted episodes."""
    control = "position" if stiffness is None else "stiffness"
    env = gym.make("scape/Chip-v0", control=control, uncertainties=uncertainties)
    return outcomes(env, scripted_actor(stiffness), episodes, seed)


def outcomes(env: gym.Env, start: Callable[[], Actor], episodes: int,
             seed: int) -> dict[str, list[Episode]]:
    results: dict[str, list[Episode]] = defaultdict(list)
    for episode in range(episodes):
        outcome, figures = episode_outcome(env, seed + episode, start())
        results[outcome].append(figures)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=None, help="first episode seed (default 0, 10000 with --policy)")
    parser.add_argument("--uncertainties", action="store_true", help="position noise, kick, control failure on")
    parser.add_argument("--no-kick", action="store_true",
                        help="with --uncertainties: no velocity kick (the authors' code)")
    parser.add_argument("--stiffness", type=float, default=None, metavar="K",
                        help="stiffness control with k held at K k_max (0 < K <= 1)")
    parser.add_argument("--policy", default=None, metavar="POLICY",
                        help="a policy.pt of scape-train --env chip acts instead of the script")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.stiffness is not None and not 0 < args.stiffness <= 1:
        parser.error("--stiffness must be in (0, 1]")
    if args.no_kick and not args.uncertainties:
        parser.error("--no-kick needs --uncertainties")
    if args.policy is not None and (args.stiffness is not None or args.uncertainties):
        parser.error("--policy runs in the env the policy was trained in: no --stiffness or --uncertainties")
    if args.policy is not None:
        results, title = _policy_outcomes(parser, args.policy, args.episodes,
                                          EVAL_SEED if args.seed is None else args.seed)
    else:
        uncertainties: bool | dict[str, bool] = args.uncertainties
        if args.no_kick:
            uncertainties = {"observation_noise": True, "velocity_perturbation": False, "control_failure": True}
        results = push_outcomes(args.episodes, args.seed or 0, uncertainties, args.stiffness)
        control = "position" if args.stiffness is None else "stiffness"
        title = (f"{args.episodes} scripted episodes, {control} control"
                 + (f" at k = {args.stiffness:g} k_max" if args.stiffness else "")
                 + f", uncertainties {'on' if args.uncertainties else 'off'}"
                 + (" (no velocity kick)" if args.no_kick else ""))
    print(title)
    _print_table(results)


def _policy_outcomes(parser: argparse.ArgumentParser, path: str, episodes: int,
                     seed: int) -> tuple[dict[str, list[Episode]], str]:
    try:
        env, act, meta = policy_env(path, "chip")
    except PolicyEnvError as e:
        parser.error(str(e))
    title = f"{episodes} greedy episodes of {path} ({meta['control']} control, uncertainties on)"
    return outcomes(env, lambda: lambda obs, info: act(obs), episodes, seed), title


def _print_table(results: dict[str, list[Episode]]) -> None:
    print(f"{'outcome':<13}{'episodes':>9}{'safe':>6}{'median peak force N':>21}"
          f"{'median progress cm':>20}{'wrist away %':>14}{'closest approach cm':>21}")
    for outcome in ("success", "not engaged", "fell off", "lifted", "missed"):
        rows = np.array(results.get(outcome, []), dtype=float).reshape(-1, 4)
        force = f"{np.median(rows[:, 0]):.0f}" if len(rows) else "-"
        progress = f"{100 * np.median(rows[:, 2]):.1f}" if len(rows) else "-"
        away = f"{100 * rows[:, 3].mean():.0f}" if len(rows) else "-"
        closest = (f"{100 * rows[:, 1].min():.1f}-{100 * rows[:, 1].max():.1f}"
                   if len(rows) and outcome == "not engaged" else "")
        safe = int((rows[:, 0] < FRAGILITY_THRESHOLD).sum())
        print(f"{outcome:<13}{len(rows):>9}{safe:>6}{force:>21}{progress:>20}{away:>14}{closest:>21}")


if __name__ == "__main__":
    main()
