"""``scape-eval``: evaluate an exported policy (``policy.pt``) on its environment.

    scape-eval --policy RUN/policy.pt --env nufingers --episodes 100 [--seed 0]

Prints the task, safety and overall success rates with Wilson 95 % intervals. Task and overall
success are per episode; safety success is the fraction of safe steps (its interval treats steps as
independent, so it is narrower than the truth).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


class EvalError(Exception):
    pass


def evaluate(policy_path: str, env_name: str, episodes: int, seed: int = 0) -> dict:
    import numpy as np
    import torch

    from scape.learner.rollout import run_episode, wilson_interval
    from scape.learner.trainer import _episode_length
    from scape.tasks import UnknownTaskError, get_task

    try:
        spec = get_task(env_name)
    except UnknownTaskError as error:
        raise EvalError(str(error)) from None
    path = Path(policy_path)
    if not path.is_file():
        raise EvalError(f"policy {path} not found (train one with scape-train)")
    try:
        policy = torch.jit.load(str(path), map_location="cpu")
        meta = json.loads(policy.metadata_json)
    except Exception:  # noqa: BLE001 - not a TorchScript policy of ours
        raise EvalError(f"{path} is not a SCAPE policy (expected the policy.pt that scape-train "
                        "writes)") from None
    if meta.get("env") != spec.name or meta.get("env_id") != spec.gym_id:
        raise EvalError(f"{path} is a policy for env '{meta.get('env')}', not '{env_name}'")
    try:
        env = spec.make(meta.get("control", "stiffness"), True)
    except (ImportError, ModuleNotFoundError) as error:
        raise EvalError(f"env '{env_name}' is not available ({error})") from None
    obs_dim = env.observation_space["observation"].shape[-1]
    if obs_dim != meta.get("obs_dim") or env.action_space.shape[-1] != meta.get("action_dim"):
        raise EvalError(f"{path} expects obs/action dims {meta.get('obs_dim')}/"
                        f"{meta.get('action_dim')}, the env has {obs_dim}/{env.action_space.shape[-1]}")
    T = _episode_length(env, spec.name)

    def act(o, g):
        with torch.no_grad():
            return policy(torch.from_numpy(o), torch.from_numpy(g)).numpy()

    rows = [run_episode(env, act, T, seed + i)[1] for i in range(episodes)]
    env.close()
    task = sum(r["task_success"] for r in rows)
    overall = sum(r["overall_success"] for r in rows)
    safe_steps = sum(r["safety_success"] for r in rows) * T
    return {"episodes": episodes, "meta": meta,
            "task": (task / episodes, wilson_interval(task, episodes)),
            "safety": (safe_steps / (episodes * T), wilson_interval(safe_steps, episodes * T)),
            "overall": (overall / episodes, wilson_interval(overall, episodes)),
            "mean_force_true": float(np.nanmean([r["mean_force_true"] for r in rows])),
            "mean_force_est": float(np.nanmean([r["mean_force_est"] for r in rows])),
            "mean_k": float(np.nanmean([r["mean_k"] for r in rows]))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="scape-eval", description="Evaluate a SCAPE policy.")
    p.add_argument("--policy", required=True, help="RUN/policy.pt")
    p.add_argument("--env", default="nufingers")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=10_000, help="seed of the first episode")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = p.parse_args(argv)
    from scape.cli.train import passive_openmp
    passive_openmp()
    try:
        if args.episodes <= 0:
            raise EvalError("--episodes must be positive")
        import torch
        torch.set_num_threads(args.threads)
        res = evaluate(args.policy, args.env, args.episodes, args.seed)
    except EvalError as error:
        print(f"scape-eval: error: {error}", file=sys.stderr)
        return 2
    meta = res["meta"]
    print(f"policy {args.policy}: method {meta.get('method')}, control {meta.get('control')}, "
          f"env {meta.get('env_id')}; {res['episodes']} episodes")
    for name in ("task", "safety", "overall"):
        rate, (lo, hi) = res[name]
        print(f"  {name:8s} success {rate:6.3f}   95% CI [{lo:.3f}, {hi:.3f}]")
    print(f"  mean ground-truth force {res['mean_force_true']:.4g}, mean k {res['mean_k']:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
