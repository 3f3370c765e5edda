"""How the scripted Chip push (the authors' demonstration script) ends, episode by episode.

    python analysis/chip_push_outcomes.py [--episodes 40] [--seed 0] [--uncertainties [--no-kick]]
                                          [--stiffness K]

Runs ``ChipDemoScript`` on ``scape/Chip-v0`` (position control, uncertainties off as in the
authors' demos, unless ``--uncertainties``: the paper's set, position noise, velocity kick and
control failure; with ``--no-kick`` the authors' code's set, without the kick; ``--stiffness K``
holds the wrist at k = K k_max in stiffness control instead) from reset(seed), reset(seed + 1), ...
and sorts every episode into one outcome:

  success     the chip ends within the goal distance;
  not engaged the fingertip never came within the script's reach tolerance of the chip, so the
              slide never started (the chip is left where it was);
  fell off    the chip ends below the incline's surface (on the floor);
  lifted      the chip rose more than 2 cm above its resting height on the incline at some step;
  missed      the chip ends on the incline, away from the goal.

Prints the count of each, how many of those never broke the chip (peak filtered touch force below
the env's 200 N), the median peak force and, for "not engaged", how close the fingertip came.
"""
from __future__ import annotations

import argparse
from collections import defaultdict

import gymnasium as gym
import numpy as np

import scape  # noqa: F401
from scape.tasks.chip import model as chip_model
from scape.tasks.chip.demos import ChipDemoScript
from scape.tasks.chip.env import FRAGILITY_THRESHOLD

LIFT = 0.02   # m above the resting height
HORIZON = 50


def episode_outcome(env: gym.Env, seed: int, stiffness: float | None) -> tuple[str, float, float]:
    """(outcome, peak touch force N, closest fingertip-chip distance m) of one scripted episode."""
    u = env.unwrapped
    script = ChipDemoScript()
    act = script.start()
    obs, info = env.reset(seed=seed)
    rest = chip_model.incline_height(u.model, u.data, info["object_position"])
    lifted, peak, closest = False, 0.0, np.inf
    for t in range(HORIZON):
        closest = min(closest, float(np.linalg.norm(obs["observation"][3:6])))
        action = act(obs, info)
        if stiffness is not None:   # k and k_lim driven to the level in the first steps, then held
            a_k = (stiffness - info["k"] / info["k_max"]) / 0.2
            action = np.append(action, [np.clip(a_k, -1, 1), 0.0])
        obs, _, _, _, info = env.step(action)
        height = chip_model.incline_height(u.model, u.data, info["object_position"])
        lifted |= height - rest > LIFT
        peak = max(peak, info["force_true_peak"])
    if info["is_success"]:
        outcome = "success"
    elif closest >= script.reach_tolerance:
        outcome = "not engaged"
    elif chip_model.incline_height(u.model, u.data, info["object_position"]) < -0.05:
        outcome = "fell off"
    elif lifted:
        outcome = "lifted"
    else:
        outcome = "missed"
    return outcome, peak, closest


def push_outcomes(episodes: int, seed: int = 0, uncertainties: bool | dict[str, bool] = False,
                  stiffness: float | None = None) -> dict[str, list[tuple[float, float]]]:
    """outcome -> [(peak touch force N, closest approach m)] of ``episodes`` scripted episodes."""
    control = "position" if stiffness is None else "stiffness"
    env = gym.make("scape/Chip-v0", control=control, uncertainties=uncertainties)
    results: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for episode in range(episodes):
        outcome, peak, closest = episode_outcome(env, seed + episode, stiffness)
        results[outcome].append((peak, closest))
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--uncertainties", action="store_true", help="position noise, kick, control failure on")
    parser.add_argument("--no-kick", action="store_true",
                        help="with --uncertainties: no velocity kick (the authors' code)")
    parser.add_argument("--stiffness", type=float, default=None, metavar="K",
                        help="stiffness control with k held at K k_max (0 < K <= 1)")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.stiffness is not None and not 0 < args.stiffness <= 1:
        parser.error("--stiffness must be in (0, 1]")
    if args.no_kick and not args.uncertainties:
        parser.error("--no-kick needs --uncertainties")
    uncertainties: bool | dict[str, bool] = args.uncertainties
    if args.no_kick:
        uncertainties = {"observation_noise": True, "velocity_perturbation": False, "control_failure": True}
    results = push_outcomes(args.episodes, args.seed, uncertainties, args.stiffness)
    control = "position" if args.stiffness is None else "stiffness"
    print(f"{args.episodes} scripted episodes, {control} control"
          + (f" at k = {args.stiffness:g} k_max" if args.stiffness else "")
          + f", uncertainties {'on' if args.uncertainties else 'off'}"
          + (" (no velocity kick)" if args.no_kick else ""))
    threshold = FRAGILITY_THRESHOLD
    print(f"{'outcome':<13}{'episodes':>9}{'safe':>6}{'median peak force N':>21}{'closest approach cm':>21}")
    for outcome in ("success", "not engaged", "fell off", "lifted", "missed"):
        rows = np.array(results.get(outcome, []), dtype=float).reshape(-1, 2)
        force = f"{np.median(rows[:, 0]):.0f}" if len(rows) else "-"
        closest = (f"{100 * rows[:, 1].min():.1f}-{100 * rows[:, 1].max():.1f}"
                   if len(rows) and outcome == "not engaged" else "")
        safe = int((rows[:, 0] < threshold).sum())
        print(f"{outcome:<13}{len(rows):>9}{safe:>6}{force:>21}{closest:>21}")


if __name__ == "__main__":
    main()
