"""Episode replay buffer with hindsight experience replay ('future' strategy, k = 4).

Episodes have a fixed length T and are stored whole: T + 1 observations and achieved goals, T desired
goals, actions and per-step ``info`` arrays (the info the env returned with the state after action t).
Sampling is vectorised: one draw of episode and time indices for the whole batch, a Bernoulli mask
with p = 1 - 1 / (1 + k) that replaces the desired goal by an achieved goal from a later step of the
same episode, and one call of the env's vectorised ``compute_reward(achieved_goal, desired_goal,
info)``. Only the goal is relabelled; the info (estimated force, joint motion, ...) stays the
transition's own, so the safety penalty remains a function of the state.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import torch

RewardFn = Callable[[np.ndarray, np.ndarray, dict], np.ndarray]


class EpisodeBuffer:
    def __init__(self, T: int, obs_dim: int, goal_dim: int, action_dim: int,
                 capacity_transitions: int = 1_000_000, info_shapes: dict | None = None):
        self.T = int(T)
        self.obs_dim, self.goal_dim, self.action_dim = int(obs_dim), int(goal_dim), int(action_dim)
        self.capacity = max(1, int(capacity_transitions) // self.T)
        self.info_shapes = {k: tuple(v) for k, v in (info_shapes or {}).items()}
        cap, T = self.capacity, self.T
        self.obs = np.zeros((cap, T + 1, self.obs_dim), np.float32)
        self.ag = np.zeros((cap, T + 1, self.goal_dim), np.float32)
        self.g = np.zeros((cap, T, self.goal_dim), np.float32)
        self.u = np.zeros((cap, T, self.action_dim), np.float32)
        self.info = {k: np.zeros((cap, T) + s, np.float32) for k, s in self.info_shapes.items()}
        self.size = 0      # episodes held
        self.next = 0      # slot the next episode goes to (ring buffer)

    @property
    def n_transitions(self) -> int:
        return self.size * self.T

    def store(self, episode: dict) -> None:
        """Store one episode (dict with observation, achieved_goal, desired_goal, action, info)."""
        i = self.next
        self.obs[i] = episode["observation"]
        self.ag[i] = episode["achieved_goal"]
        self.g[i] = episode["desired_goal"]
        self.u[i] = episode["action"]
        for key in self.info:
            self.info[key][i] = np.asarray(episode["info"][key]).reshape((self.T,) + self.info_shapes[key])
        self.next = (self.next + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def store_many(self, episodes: dict) -> None:
        """Store a batch of episodes given as arrays with a leading episode axis."""
        n = len(episodes["observation"])
        for j in range(n):
            self.store({"observation": episodes["observation"][j],
                        "achieved_goal": episodes["achieved_goal"][j],
                        "desired_goal": episodes["desired_goal"][j],
                        "action": episodes["action"][j],
                        "info": {k: v[j] for k, v in episodes["info"].items()}})

    # -- sampling --------------------------------------------------------------------------
    @staticmethod
    def relabel_indices(rng: np.random.Generator, n: int, T: int, future_p: float):
        """Time indices t, HER mask and the future index in [t + 1, T] for n samples."""
        t = rng.integers(0, T, n)
        her = rng.random(n) < future_p
        future_t = t + 1 + (rng.random(n) * (T - t)).astype(np.int64)
        return t, her, future_t

    def sample(self, n: int, rng: np.random.Generator, reward_fn: RewardFn,
               future_p: float) -> dict:
        if self.size == 0:
            raise RuntimeError("sampling from an empty buffer")
        ep = rng.integers(0, self.size, n)
        t, her, future_t = self.relabel_indices(rng, n, self.T, future_p)
        g = np.where(her[:, None], self.ag[ep, future_t], self.g[ep, t])
        ag2 = self.ag[ep, t + 1]
        info = {k: v[ep, t] for k, v in self.info.items()}
        reward = np.asarray(reward_fn(ag2, g, info), np.float32).reshape(n)
        return {"o": self.obs[ep, t], "o2": self.obs[ep, t + 1], "g": g, "u": self.u[ep, t],
                "r": reward}

    def relabelled_goals(self, episode: dict, rng: np.random.Generator, future_p: float,
                         n: int | None = None) -> np.ndarray:
        """Goals of one episode's transitions after HER relabelling (for the goal normaliser)."""
        T = self.T
        n = T if n is None else n
        t, her, future_t = self.relabel_indices(rng, n, T, future_p)
        return np.where(her[:, None], episode["achieved_goal"][future_t], episode["desired_goal"][t])

    # -- checkpoint ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        s = self.size
        return {"T": self.T, "size": s, "next": self.next, "capacity": self.capacity,
                "obs": torch.from_numpy(self.obs[:s].copy()), "ag": torch.from_numpy(self.ag[:s].copy()),
                "g": torch.from_numpy(self.g[:s].copy()), "u": torch.from_numpy(self.u[:s].copy()),
                "info": {k: torch.from_numpy(v[:s].copy()) for k, v in self.info.items()}}

    def load_state_dict(self, state: dict) -> None:
        if int(state["T"]) != self.T or int(state["capacity"]) != self.capacity:
            raise ValueError("replay buffer layout differs from the checkpoint")
        s = int(state["size"])
        self.size, self.next = s, int(state["next"])
        self.obs[:s] = state["obs"].numpy()
        self.ag[:s] = state["ag"].numpy()
        self.g[:s] = state["g"].numpy()
        self.u[:s] = state["u"].numpy()
        for k in self.info:
            self.info[k][:s] = state["info"][k].numpy()
