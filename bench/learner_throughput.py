"""Gradient steps per second of the SCAPE learner against Stable-Baselines3's DDPG + HER.

Both learners train the same 3x256 actor and critic with batches of 256 (``--workers N``: N x 256,
the batch of ``scape-train --workers N``) on the same environment
(NuFingers when it is available, else the tests' 1-D point env), with 'future' HER relabelling
(k = 4) inside every step, on buffers filled with the same number of random-action episodes. Measured
in the same run, one after the other, on each torch thread count asked for; this learner with its
layers multiplied in float32 and in bfloat16 (``matmul_dtype``, see ``scape/learner/mlp_kernels.py``;
bfloat16 only where the CPU has AMX), each eager and compiled (``compile``; the 20 steps of warm-up
before the clock starts include the compilation):

    python bench/learner_throughput.py [--steps 400] [--threads 1,2] [--episodes 100] [--workers 1]

The headline ratio is the best configuration of this learner over the best of SB3. Run it on a
quiet machine: OpenMP's spinning (the default wait policy, not overridden here) is what makes two
threads pay off, and it is also what makes them collapse when another process wants the core.

SB3 is timed through ``model.train(gradient_steps, batch_size)`` after filling its buffer with
``learning_starts`` random steps, i.e. its HerReplayBuffer sampling and its DDPG update with the
per-step target update. SB3 is only needed for this benchmark (pip install stable-baselines3).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def make_env(name: str):
    if name == "nufingers":
        from scape.tasks import get_task
        return get_task("nufingers").make("stiffness", True)
    from learner_toy_env import make_toy
    return make_toy("stiffness")


def pick_env() -> str:
    try:
        make_env("nufingers").close()
        return "nufingers"
    except Exception:  # noqa: BLE001 - any failure means: not available yet
        return "toy"


def bench_scape(env_name: str, episodes: int, steps: int, seed: int, matmul_dtype: str,
                compile: bool, workers: int = 1) -> float:
    from scape.learner.ddpg_bc import AgentConfig, DDPGBC
    from scape.learner.her_replay import EpisodeBuffer
    from scape.learner.rollout import reward_info_shapes, run_episode
    from scape.learner.trainer import _episode_length

    env = make_env(env_name)
    T = _episode_length(env, env_name)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    obs2, _, _, _, info = env.step(env.action_space.sample())
    reward_fn = env.unwrapped.compute_reward
    shapes = reward_info_shapes(reward_fn, obs2["achieved_goal"], obs2["desired_goal"], info)
    od, gd, ad = obs["observation"].shape[0], obs["desired_goal"].shape[0], env.action_space.shape[0]
    buf = EpisodeBuffer(T, od, gd, ad, 1_000_000, shapes)
    agent = DDPGBC(AgentConfig(od, gd, ad, T, matmul_dtype=matmul_dtype, compile=compile,
                               workers=workers))
    for i in range(episodes):
        ep, _ = run_episode(env, lambda o, g: rng.uniform(-1, 1, ad), T, seed + i, shapes)
        buf.store(ep)
        agent.o_norm.update(ep["observation"])
        agent.g_norm.update(ep["desired_goal"])
    future_p = 0.8

    half = 128 * workers

    def step():  # as the trainer: N x 128 replay + N x 128 cloning rows, HER in both
        a = buf.sample(half, rng, reward_fn, future_p)
        b = buf.sample(half, rng, reward_fn, future_p)
        batch = {k: torch.from_numpy(np.concatenate([a[k], b[k]])) for k in a}
        agent.update(batch["o"], batch["g"], batch["o2"], batch["u"], batch["r"], half)

    for _ in range(20):
        step()
    t0 = time.perf_counter()
    for i in range(steps):
        step()
        if i % 40 == 39:
            agent.update_targets()
    return steps / (time.perf_counter() - t0)


def bench_sb3(env_name: str, episodes: int, steps: int, seed: int, workers: int = 1) -> float:
    import gymnasium
    from stable_baselines3 import DDPG, HerReplayBuffer

    class Adapter(gymnasium.Wrapper):
        def compute_reward(self, achieved_goal, desired_goal, infos):
            if isinstance(infos, dict):
                return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, infos)
            keys = self._keys
            batched = {k: np.asarray([inf[k] for inf in infos], np.float32) for k in keys}
            return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, batched)

    base = make_env(env_name)
    env = Adapter(base)
    from scape.learner.rollout import info_shapes
    env.reset(seed=seed)
    _, _, _, _, info = env.step(env.action_space.sample())
    env._keys = list(info_shapes(info))
    from scape.learner.trainer import _episode_length
    T = _episode_length(base, env_name)
    model = DDPG("MultiInputPolicy", env, learning_rate=1e-3, buffer_size=1_000_000,
                 learning_starts=episodes * T, batch_size=256 * workers, gamma=1 - 1 / T, tau=0.05,
                 replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future",
                                           copy_info_dict=True),  # the penalty reads info
                 policy_kwargs=dict(net_arch=[256, 256, 256]), seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=episodes * T)
    model.train(gradient_steps=20, batch_size=256 * workers)
    t0 = time.perf_counter()
    model.train(gradient_steps=steps, batch_size=256 * workers)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    from scape.learner.mlp_kernels import bfloat16_matmul_is_fast

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--threads", default="1,2", help="comma-separated torch thread counts")
    parser.add_argument("--env", choices=["auto", "nufingers", "toy"], default="auto")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--workers", type=int, default=1, help="batch = workers x 256")
    args = parser.parse_args()
    env_name = pick_env() if args.env == "auto" else args.env
    dtypes = ["float32"] + (["bfloat16"] if bfloat16_matmul_is_fast() else [])
    results: dict[tuple[str, int], list[float]] = {}
    for threads in (int(t) for t in args.threads.split(",")):
        torch.set_num_threads(threads)
        for r in range(args.repeats):   # interleaved, so drifting machine load hits all alike
            for dtype in dtypes:
                for compiled in (False, True):
                    name = f"SCAPE learner, {dtype}{', compiled' if compiled else ''}"
                    results.setdefault((name, threads), []).append(
                        bench_scape(env_name, args.episodes, args.steps, r, dtype, compiled,
                                    args.workers))
            results.setdefault(("SB3 DDPG+HER, float32", threads), []).append(
                bench_sb3(env_name, args.episodes, args.steps, r, args.workers))
    print(f"env {env_name}, batch {args.workers} x 256, 3x256 MLPs, HER future k=4, "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '(default)')}")
    for (name, threads), runs in results.items():
        print(f"{name:34s} {threads} thread(s): {max(runs):7.1f} gradient steps/s  "
              f"(runs: {', '.join(f'{x:.1f}' for x in runs)})")
    best = {}
    for (name, threads), runs in results.items():
        key = name.split(",")[0]
        if max(runs) > best.get(key, (0.0, ""))[0]:
            best[key] = (max(runs), f"{name}, {threads} thread(s)")
    ours, theirs = best["SCAPE learner"], best["SB3 DDPG+HER"]
    print(f"best: {ours[1]} {ours[0]:.1f}/s vs {theirs[1]} {theirs[0]:.1f}/s")
    print(f"ratio         : {ours[0] / theirs[0]:8.2f}x")


if __name__ == "__main__":
    main()
