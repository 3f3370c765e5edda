"""DDPG with behaviour cloning from demonstrations (Nair et al. 2018), as SCAPE trains it.

One gradient step (``DDPGBC.update``) on a batch whose last ``n_bc`` rows are the cloning half
(demonstrations, or the agent's own replay once the imitation regulator has switched; the trainer
decides which, this module only sees rows):

  critic   y = clip(r + gamma * Q'(s', pi'(s')), -1 / (1 - gamma), 0)        (no terminal mask)
           L_Q = mean (y - Q(s, a))^2                                        over the whole batch
  actor    L_pi = -w_q * mean Q(s, pi(s)) + w_q * l2 * mean pi(s)^2          over the whole batch
                  + w_bc * SUM_{j in cloning half} 1[Q(s_j, a_j) > Q(s_j, pi(s_j))] ||pi(s_j) - a_j||^2

with w_q = 0.001, l2 = 1, w_bc = 0.01 when cloning, and w_q = 1 without demonstrations. The indicator
is the Q-filter; with ``q_filter=False`` (in the config, or for one ``update``: the trainer's
pre-training on the demonstrations) every cloning row is cloned. With ``cloned_dims`` = m > 0 the
cloning error covers only the first m action entries (e.g. the pose part, without the stiffness
entries of augmented demonstrations). Both gradients are taken with
the critic as it was before this step (as the reference implementation computes them in one graph),
then both Adam steps are applied. Target networks follow with polyak 0.95 once per cycle
(``update_targets``).

Optionally a frozen base policy supplies the first action entries (the hybrid baseline's stage 2:
the position part comes from the stage-1 policy, the actor here learns only the stiffness part).

``algorithm="td3"`` swaps the actor-critic for TD3's (Fujimoto et al. 2018) under the same cloning
term, Q-filter and regulator, an option beside the paper's DDPG: two critics, whose smaller target
value is the critic target, ``y = clip(r + gamma * min_i Q_i'(s', clip(pi'(s') + e, -1, 1)), ...)``
with target-policy noise ``e = clip(N(0, 0.2), -0.5, 0.5)``; both critics learn from y; the actor
(and the Q-filter) use the first critic, and the actor steps only every ``policy_delay``-th update.
With ``filter_critic="second"`` the Q-filter compares Q_2(s, a_demo) with Q_2(s, pi(s)) instead:
the actor climbs Q_1, so near the demonstrations pi(s) is a local ascent of Q_1 and wins the
comparison under Q_1 whatever the demonstration is worth; Q_2 learns from the same target but is
not climbed.

With ``filter_margin="td-error"`` a row is cloned unless the filter's critic prefers pi(s) by more
than its own error: 1[Q(s, a_demo) > Q(s, pi(s)) - sqrt(L)], L that critic's mean squared TD error
on this batch. The filter's margins are mostly far below that error (docs/learner.md), so the plain
comparison decides those rows by the critic's noise; with the margin it acts only where the critic
is surer than it is wrong.

With ``filter_scope="parts"`` the filter decides the pose part and the stiffness part of a
stiffness-control action (its last ``stiffness_dims`` entries, [a_k, a_klim]) apart: the demo's
pose entries are cloned where Q(s, [a_pose, pi_stiff(s)]) > Q(s, pi(s)) - margin, its stiffness
entries where Q(s, [pi_pose(s), a_stiff]) > Q(s, pi(s)) - margin. One decision for the whole action
clones a demonstration's motion only together with its stiffness: from demonstrations replayed at
several stiffnesses, a good motion at a crushing stiffness is refused whole, and a safe stiffness
during a poor motion too. Without stiffness entries (position control) the parts are the action.
``filter_margin="td-error-pose"`` (with ``"parts"``) gives the TD-error margin to the pose part's
decision only; the stiffness part keeps the plain comparison.

With ``q_term="normalized"`` the actor's Q term is weighed w_q / max(1, mean |Q(s, pi(s))|) over
the batch (detached), as TD3+BC (Fujimoto and Gu 2021) weighs it against its cloning term: the
returns grow from about -1 to -1 / (1 - gamma) as the critic learns the horizon, and with the
fixed weight the Q term's gradient grows with them while the cloning term's does not. The
normalised weight keeps the balance the paper's weights have at |Q| = 1.
"""
from __future__ import annotations

import copy
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from scape.learner.mlp_kernels import MATMUL_DTYPES, LinearStack
from scape.learner.networks import Actor, Critic
from scape.learner.normalizer import Normalizer


REFERENCE_CLONING_ROWS = 128   # the authors' cloning rows per worker and step (of a batch of 256)


@dataclass
class AgentConfig:
    obs_dim: int
    goal_dim: int
    action_dim: int
    T: int
    hidden: int = 256
    layers: int = 3
    lr_actor: float = 1e-3
    lr_critic: float = 1e-3
    polyak: float = 0.95
    action_l2: float = 1.0
    q_weight: float = 0.001      # weight of -mean Q in the actor loss (1.0 without demos)
    bc_weight: float = 0.01      # weight of the summed cloning error
    q_filter: bool = True
    cloned_dims: int = 0         # >0: only the first cloned_dims action entries are cloned
    norm_clip: float = 5.0
    norm_std_floor: float = 0.01
    input_clip: float = 200.0
    base_action_dim: int = 0     # >0: the first entries come from a frozen base policy (hybrid)
    base_obs_dim: int = 0        # the base policy sees observation[..., :base_obs_dim]
    matmul_dtype: str = "float32"  # of all layers but the last in update (mlp_kernels)
    compile: bool = False          # torch.compile the gradient computation (falls back if it fails)
    workers: int = 1               # the batch joins this many workers' batches (see bc_scale)
    cloning_rows: int = REFERENCE_CLONING_ROWS  # cloning rows of one worker's batch
    algorithm: str = "ddpg"        # ddpg (the paper's) | td3 (module docstring)
    target_noise: float = 0.2      # td3: std of the target-policy noise ...
    target_noise_clip: float = 0.5  # ... clipped to +-this
    policy_delay: int = 2          # td3: the actor steps every policy_delay-th update
    filter_critic: str = "first"   # td3: the critic the Q-filter asks: first | second
    filter_margin: str = "none"    # none | td-error | td-error-pose: the Q-filter's tolerance (module docstring)
    filter_scope: str = "action"   # action | parts: one Q-filter decision per action, or per part
    stiffness_dims: int = 0        # the action's last entries that are the stiffness part
    q_term: str = "fixed"          # fixed | normalized: the actor's Q-term weight (module docstring)

    @property
    def bc_scale(self) -> float:
        """Weight of the summed cloning error: bc_weight, for the authors' 128 cloning rows of one
        worker. With N workers the batch is N workers' batches side by side; every other term is a
        mean, so one step on it equals the average of the N workers' gradients, and the summed term
        matches once divided by N. A larger batch per worker (more ``cloning_rows``) is scaled the
        same way, so that it changes the gradient's noise, not the balance of its terms."""
        return self.bc_weight * (REFERENCE_CLONING_ROWS / self.cloning_rows) / self.workers

    @property
    def gamma(self) -> float:
        return 1.0 - 1.0 / self.T

    @property
    def clip_return(self) -> float:
        return 1.0 / (1.0 - self.gamma)

    @property
    def twin(self) -> bool:
        return self.algorithm == "td3"

    def to_dict(self) -> dict:
        return asdict(self)


ALGORITHMS = ("ddpg", "td3")
FILTER_CRITICS = ("first", "second")
FILTER_MARGINS = ("none", "td-error", "td-error-pose")
FILTER_SCOPES = ("action", "parts")
Q_TERMS = ("fixed", "normalized")


def _compiled(fn):
    """``torch.compile(fn)`` (one graph; the element-wise work fused into a few kernels), falling
    back to ``fn`` with a warning where compiling fails, e.g. on a machine without a C++ compiler."""
    compiled = torch.compile(fn, dynamic=False)
    current = [compiled]

    def call(*args):
        try:
            return current[0](*args)
        except Exception as error:  # noqa: BLE001 - any compiler failure: run uncompiled
            if current[0] is fn:
                raise
            warnings.warn(f"torch.compile failed ({type(error).__name__}: {error}); the gradient "
                          "step runs uncompiled", RuntimeWarning, stacklevel=2)
            current[0] = fn
            return fn(*args)
    return call


def _adam(params, lr: float) -> torch.optim.Adam:
    """Adam (beta 0.9 / 0.999, eps 1e-8); the fused kernel where this torch has it (same maths)."""
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr, foreach=True)


def explored(action: np.ndarray, rng: np.random.Generator, noise_eps: float | np.ndarray,
             random_eps: float, random_last: int = 0) -> np.ndarray:
    """The exploration of one action: Gaussian noise (one std, or one per entry), clipped to
    [-1, 1], then with probability ``random_eps`` a uniform random action (all of it, or with
    ``random_last`` = m its last m entries only)."""
    action = np.clip(action + noise_eps * rng.standard_normal(action.shape), -1.0, 1.0)
    if rng.random() < random_eps:
        drawn = rng.uniform(-1.0, 1.0, action.shape)
        action = drawn if random_last == 0 else np.concatenate(
            [action[:-random_last], drawn[-random_last:]])
    return action


class DDPGBC:
    def __init__(self, config: AgentConfig, base_policy: torch.jit.ScriptModule | None = None):
        self.cfg = c = config
        if c.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got '{c.algorithm}'")
        if c.filter_critic not in FILTER_CRITICS or (c.filter_critic == "second" and not c.twin):
            raise ValueError(f"filter_critic must be one of {', '.join(FILTER_CRITICS)} "
                             f"('second' needs td3's twin critic), got '{c.filter_critic}'")
        if c.filter_margin not in FILTER_MARGINS:
            raise ValueError(f"filter_margin must be one of {', '.join(FILTER_MARGINS)}, "
                             f"got '{c.filter_margin}'")
        if c.filter_scope not in FILTER_SCOPES:
            raise ValueError(f"filter_scope must be one of {', '.join(FILTER_SCOPES)}, "
                             f"got '{c.filter_scope}'")
        if c.filter_margin == "td-error-pose" and c.filter_scope != "parts":
            raise ValueError("filter_margin 'td-error-pose' needs filter_scope 'parts'")
        if c.q_term not in Q_TERMS:
            raise ValueError(f"q_term must be one of {', '.join(Q_TERMS)}, got '{c.q_term}'")
        if not 0 <= c.stiffness_dims < c.action_dim:
            raise ValueError(f"stiffness_dims must be in [0, {c.action_dim}), got {c.stiffness_dims}")
        n_in = c.obs_dim + c.goal_dim
        self.own_action_dim = c.action_dim - c.base_action_dim
        if c.base_action_dim and base_policy is None:
            raise ValueError("base_action_dim > 0 needs a base policy")
        self.base_policy = base_policy
        self.actor = Actor(n_in, self.own_action_dim, c.hidden, c.layers)
        self.critic = Critic(n_in, c.action_dim, c.hidden, c.layers)
        self.critic2 = Critic(n_in, c.action_dim, c.hidden, c.layers) if c.twin else None
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.critic2_target = copy.deepcopy(self.critic2)
        for net in self._targets():
            for p in net.parameters():
                p.requires_grad_(False)
        if c.matmul_dtype not in MATMUL_DTYPES:
            raise ValueError(f"matmul_dtype must be one of {', '.join(MATMUL_DTYPES)}")
        dtype = MATMUL_DTYPES[c.matmul_dtype]
        self._stacks = {name: LinearStack([m for m in net.body if isinstance(m, nn.Linear)], dtype)
                        for name, net in (("actor", self.actor), ("critic", self.critic),
                                          ("actor_target", self.actor_target),
                                          ("critic_target", self.critic_target),
                                          ("critic2", self.critic2),
                                          ("critic2_target", self.critic2_target))
                        if net is not None}
        self.actor_params = list(self.actor.parameters())
        # one Adam over both critics: Adam is per parameter, so this is two Adams side by side
        self.critic_params = [p for net in (self.critic, self.critic2) if net is not None
                              for p in net.parameters()]
        self.updates = 0          # gradient steps taken (td3's policy delay counts them)
        self.actor_opt = _adam(self.actor_params, c.lr_actor)
        self.critic_opt = _adam(self.critic_params, c.lr_critic)
        self._gradient_fn = _compiled(self.gradients) if c.compile else self.gradients
        self.o_norm = Normalizer(c.obs_dim, c.norm_clip, c.norm_std_floor, c.input_clip)
        self.g_norm = Normalizer(c.goal_dim, c.norm_clip, c.norm_std_floor, c.input_clip)
        self._np_actor = None
        self._reset_stats()

    # -- policy ----------------------------------------------------------------------------
    def inputs(self, o: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.o_norm.normalize(o), self.g_norm.normalize(g)], dim=-1)

    def _full_action(self, actor: nn.Module, x: torch.Tensor, o: torch.Tensor,
                     g: torch.Tensor) -> torch.Tensor:
        own = actor(x)
        if self.base_policy is None:
            return own
        with torch.no_grad():
            base = self.base_policy(o[..., : self.cfg.base_obs_dim], g)
        return torch.cat([base, own], dim=-1)

    def policy(self, o: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        """Deterministic action for raw observation / goal tensors (no gradient)."""
        with torch.no_grad():
            return self._full_action(self.actor, self.inputs(o, g), o, g)

    def act(self, o: np.ndarray, g: np.ndarray, rng: np.random.Generator,
            noise_eps: float | np.ndarray = 0.0, random_eps: float = 0.0,
            random_last: int = 0) -> np.ndarray:
        """One action for one raw observation: Gaussian noise (one std, or one per explored
        entry), clipping, then epsilon-random (the whole explored action, or with
        ``random_last`` = m its last m entries only)."""
        if self.base_policy is None:
            u = self._act_numpy(np.asarray(o, np.float32), np.asarray(g, np.float32))
        else:
            o_t = torch.from_numpy(np.asarray(o, np.float32)).unsqueeze(0)
            g_t = torch.from_numpy(np.asarray(g, np.float32)).unsqueeze(0)
            u = self.policy(o_t, g_t)[0].numpy().astype(np.float64)
        if np.any(np.asarray(noise_eps) > 0.0) or random_eps > 0.0:
            nb = self.cfg.base_action_dim  # the frozen base part is not explored
            u[nb:] = explored(u[nb:], rng, noise_eps, random_eps, random_last)
        return u

    def _act_numpy(self, o: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The actor for one observation in numpy: per env step this is ~10x cheaper than a torch
        call and leaves the torch threads alone. Weights are re-read after every update; the copy
        is one tuple swapped in whole, so workers acting on threads share it safely."""
        versions = (self.o_norm.version, self.g_norm.version)
        cache = self._np_actor
        if cache is None or cache[0] != versions:
            cache = (versions, [(m.weight.detach().numpy().T.copy(), m.bias.detach().numpy().copy())
                                for m in self.actor.body if isinstance(m, nn.Linear)])
            self._np_actor = cache
        x = np.concatenate([self.o_norm.normalize_np(o), self.g_norm.normalize_np(g)])
        layers = cache[1]
        for w, b in layers[:-1]:
            x = np.maximum(x @ w + b, 0.0)
        w, b = layers[-1]
        return np.tanh(x @ w + b).astype(np.float64)

    def invalidate_cache(self) -> None:
        """Call after changing weights or normaliser statistics outside ``update``."""
        self._refresh_stacks()
        self._np_actor = None

    # -- learning --------------------------------------------------------------------------
    def _reset_stats(self) -> None:
        self._stats = torch.zeros(5, dtype=torch.float64)  # q_pi, critic loss, actor loss, bc pass, n
        self._n_bc_rows = 0

    def pop_stats(self) -> dict:
        s = self._stats
        n = max(float(s[4]), 1.0)
        out = {"mean_q": float(s[0]) / n, "critic_loss": float(s[1]) / n,
               "actor_loss": float(s[2]) / n,
               "bc_filter_pass": float(s[3]) / max(self._n_bc_rows, 1) if self._n_bc_rows else float("nan")}
        self._reset_stats()
        return out

    def update(self, o: torch.Tensor, g: torch.Tensor, o2: torch.Tensor, u: torch.Tensor,
               r: torch.Tensor, n_bc: int = 0, q_filter: bool = True) -> None:
        """One gradient step on both networks (the losses of the module docstring): the gradients
        (``gradients``, compiled with ``compile=True``), then the Adam steps (td3: the actor's
        only every ``policy_delay``-th update). ``q_filter=False``: this step clones every cloning
        row, whatever the config says."""
        noise, actor_step = self._td3_step_inputs(u.shape[0])
        with torch.no_grad():
            critic_grads, actor_grads, stats = self._gradient_fn(o, g, o2, u, r, n_bc, noise,
                                                                 actor_step, q_filter)
        for p, grad in zip(self.critic_params, critic_grads):
            p.grad = grad
        self.critic_opt.step()
        if actor_step:
            for p, grad in zip(self.actor_params, actor_grads):
                p.grad = grad
            self.actor_opt.step()
            self._stacks["actor"].refresh()
        for name in ("critic", "critic2"):
            if name in self._stacks:
                self._stacks[name].refresh()
        self.updates += 1
        self._np_actor = None
        self._n_bc_rows += n_bc
        self._stats[:4] += stats.double()
        self._stats[4] += 1.0

    def _td3_step_inputs(self, n: int) -> tuple[torch.Tensor | None, bool]:
        """(target-policy noise for n rows, whether the actor steps) of the next update; drawn
        here, outside the compiled step, so that compiled and eager steps see the same noise."""
        c = self.cfg
        if not c.twin:
            return None, True
        noise = (torch.randn(n, self.own_action_dim) * c.target_noise).clamp_(
            -c.target_noise_clip, c.target_noise_clip)
        return noise, self.updates % c.policy_delay == 0

    def gradients(self, o: torch.Tensor, g: torch.Tensor, o2: torch.Tensor, u: torch.Tensor,
                  r: torch.Tensor, n_bc: int = 0, target_noise: torch.Tensor | None = None,
                  actor_step: bool = True, q_filter: bool = True):
        """(critic gradients (td3: both critics', in ``critic_params`` order), actor gradients
        (None unless ``actor_step``), [mean Q(s, pi), critic loss, actor loss, rows cloned]) of one
        batch whose last ``n_bc`` rows are the cloning half; ``target_noise`` (td3) is added to
        the target actor's own action entries.

        Written as explicit forward and backward passes over the Linear layers instead of autograd
        (``mlp_kernels.LinearStack``): the same arithmetic (``update_autograd`` is the autograd
        form, the tests compare them), with no graph bookkeeping, and the critic's backward for the
        actor term computes input gradients only. With ``matmul_dtype='bfloat16'`` the layers
        multiply in bfloat16 (float32 weights, gradients, losses and Adam). Call under no_grad.
        """
        c = self.cfg
        n = o.shape[0]
        x = self.inputs(o, g)
        x2 = self.inputs(o2, g)
        actor, critic = self._stacks["actor"], self._stacks["critic"]

        # critic target: y = clip(r + gamma Q'(s', pi'(s')), -1/(1-gamma), 0) (td3: min of two)
        a2 = torch.tanh(self._stacks["actor_target"].output(x2))
        if target_noise is not None:
            a2 = (a2 + target_noise).clamp_(-1.0, 1.0)
        if self.base_policy is not None:
            a2 = torch.cat([self.base_policy(o2[..., : c.base_obs_dim], g), a2], dim=-1)
        target_in = torch.cat([x2, a2], dim=-1)
        q2 = self._stacks["critic_target"].output(target_in)[:, 0]
        if c.twin:
            q2 = torch.minimum(q2, self._stacks["critic2_target"].output(target_in)[:, 0])
        y = (r + c.gamma * q2).clamp_(-c.clip_return, 0.0)

        # forward passes with the current networks
        own_pre, actor_inputs = actor.forward(x)
        own = torch.tanh(own_pre)
        pi = own if self.base_policy is None else torch.cat(
            [self.base_policy(o[..., : c.base_obs_dim], g), own], dim=-1)
        # Q(s, a) and Q(s, pi(s)) in one pass of 2n rows (same critic weights)
        q_both, critic_inputs = critic.forward(torch.cat([torch.cat([x, u], dim=-1),
                                                          torch.cat([x, pi], dim=-1)]))
        q, q_pi = q_both[:n, 0], q_both[n:, 0]

        # critic: L_Q = mean (y - Q(s, a))^2 -> weight gradients from the first n rows only;
        # actor term -w_q mean Q(s, pi) -> input gradient of the last n rows only
        critic_loss = (y - q).square().mean()
        q_term = c.q_weight * self.q_term_scale(q_pi)
        grad_q = torch.cat([(2.0 / n) * (q - y), (-q_term / n).expand_as(q_pi)])
        critic_grads, dq_dinput = critic.backward(critic_inputs, grad_q.unsqueeze(-1),
                                                  weight_rows=n, input_rows=n if actor_step else 0)
        filter_loss = critic_loss
        if c.twin:
            q_second, second_inputs = self._stacks["critic2"].forward(torch.cat([x, u], dim=-1))
            critic_grads = critic_grads + self._stacks["critic2"].backward(
                second_inputs, (2.0 / n) * (q_second - y.unsqueeze(-1)))[0]
            if c.filter_critic == "second":
                filter_loss = (q_second[:, 0] - y).square().mean()

        # actor: L_pi = -w_q mean Q(s, pi) + w_q l2 mean pi^2 + w_bc sum_clone ||pi - a||^2
        actor_loss = -q_term * q_pi.mean() + c.q_weight * c.action_l2 * own.square().mean()
        n_pass = torch.zeros((), dtype=q.dtype)
        if n_bc > 0:
            filter_stack = self._stacks["critic2" if c.filter_critic == "second" else "critic"]
            if c.filter_critic == "second":
                filter_demo = q_second[-n_bc:, 0]
                filter_pi = filter_stack.output(torch.cat([x[-n_bc:], pi[-n_bc:]], dim=-1))[:, 0]
            else:
                filter_demo, filter_pi = q[-n_bc:], q_pi[-n_bc:]
            margin = self._filter_margin(filter_loss)
            keep = self.clone_columns(                                      # the Q-filter
                lambda xa: filter_stack.output(xa)[:, 0], x[-n_bc:], u[-n_bc:], pi[-n_bc:],
                filter_demo, filter_pi, q_filter, margin)
            actor_loss = actor_loss + c.bc_scale * self.cloning_loss(pi[-n_bc:], u[-n_bc:], keep)
            n_pass = keep.mean(dim=-1).sum()
        stats = torch.stack([q_pi.mean(), critic_loss, actor_loss, n_pass])
        if not actor_step:
            return critic_grads, None, stats
        grad_own = dq_dinput[:, x.shape[1] + c.base_action_dim:].clone()
        grad_own += (2.0 * c.q_weight * c.action_l2 / own.numel()) * own
        if n_bc > 0:
            diff = (pi[-n_bc:] - u[-n_bc:]) * self._cloned_columns(pi.shape[-1], pi.dtype)
            grad_own[-n_bc:] += (2.0 * c.bc_scale) * (keep * diff)[:, c.base_action_dim:]
        grad_pre = grad_own * (1.0 - own.square())                  # through tanh
        actor_grads, _ = actor.backward(actor_inputs, grad_pre)
        return critic_grads, actor_grads, stats

    def update_autograd(self, o: torch.Tensor, g: torch.Tensor, o2: torch.Tensor, u: torch.Tensor,
               r: torch.Tensor, n_bc: int = 0, q_filter: bool = True) -> None:
        """The same step as ``update`` through torch autograd (reference for the tests)."""
        c = self.cfg
        x = self.inputs(o, g)
        x2 = self.inputs(o2, g)
        noise, actor_step = self._td3_step_inputs(u.shape[0])

        # critic target
        with torch.no_grad():
            own2 = self.actor_target(x2)
            if noise is not None:
                own2 = (own2 + noise).clamp(-1.0, 1.0)
            a2 = own2 if self.base_policy is None else torch.cat(
                [self.base_policy(o2[..., : c.base_obs_dim], g), own2], dim=-1)
            q2 = self.critic_target(x2, a2).squeeze(-1)
            if c.twin:
                q2 = torch.minimum(q2, self.critic2_target(x2, a2).squeeze(-1))
            y = (r + c.gamma * q2).clamp_(-c.clip_return, 0.0)

        q = self.critic(x, u).squeeze(-1)
        critic_loss = (y - q).square().mean()
        self.critic_opt.zero_grad(set_to_none=True)
        both_losses = filter_loss = critic_loss
        if c.twin:
            second_loss = (y - self.critic2(x, u).squeeze(-1)).square().mean()
            both_losses = both_losses + second_loss
            if c.filter_critic == "second":
                filter_loss = second_loss
        both_losses.backward()

        # actor, through the critic as it was before this step (input gradients only)
        own = self.actor(x)
        pi = own if self.base_policy is None else torch.cat(
            [self.base_policy(o[..., : c.base_obs_dim], g).detach(), own], dim=-1)
        q_pi = self.critic(x, pi).squeeze(-1)
        q_term = c.q_weight * self.q_term_scale(q_pi.detach())
        actor_loss = -q_term * q_pi.mean() + c.q_weight * c.action_l2 * own.square().mean()
        n_pass = 0.0
        if n_bc > 0:
            filter_critic = self.critic2 if c.filter_critic == "second" else self.critic
            with torch.no_grad():
                filter_demo = filter_critic(x[-n_bc:], u[-n_bc:]).squeeze(-1)
                filter_pi = filter_critic(x[-n_bc:], pi[-n_bc:]).squeeze(-1)
                margin = self._filter_margin(filter_loss.detach())
                keep = self.clone_columns(
                    lambda xa: filter_critic.body(xa).squeeze(-1), x[-n_bc:], u[-n_bc:],
                    pi[-n_bc:].detach(), filter_demo, filter_pi, q_filter, margin)
            actor_loss = actor_loss + c.bc_scale * self.cloning_loss(pi[-n_bc:], u[-n_bc:], keep)
            n_pass = float(keep.mean(dim=-1).sum())
            self._n_bc_rows += n_bc
        grads = torch.autograd.grad(actor_loss, self.actor_params)
        for p, grad in zip(self.actor_params, grads):
            p.grad = grad

        self.critic_opt.step()
        if actor_step:
            self.actor_opt.step()
        self.updates += 1
        self._refresh_stacks()
        self._np_actor = None

        with torch.no_grad():
            self._stats += torch.tensor([float(q_pi.detach().mean()), float(critic_loss),
                                         float(actor_loss), n_pass, 1.0], dtype=torch.float64)

    def cloning_loss(self, pi: torch.Tensor, a_demo: torch.Tensor,
                     keep: torch.Tensor) -> torch.Tensor:
        """Summed squared cloning error over the entries the Q-filter passed (``keep``, per row
        and action entry, from :meth:`clone_columns`)."""
        return (keep * (pi - a_demo).square()).sum()

    def _cloned_columns(self, action_dim: int, dtype: torch.dtype) -> torch.Tensor:
        """1 on the action entries the cloning term covers (the first ``cloned_dims``, or all)."""
        columns = torch.ones(action_dim, dtype=dtype)
        if self.cfg.cloned_dims > 0:
            columns[self.cfg.cloned_dims:] = 0.0
        return columns

    def clone_mask(self, q_demo: torch.Tensor, q_pi: torch.Tensor, q_filter: bool = True,
                   margin: torch.Tensor | float = 0.0) -> torch.Tensor:
        """The Q-filter per row: 1 where Q(s, a_demo) > Q(s, pi(s)) - margin; all ones without
        the filter (in the config, or ``q_filter=False`` for this call)."""
        if self.cfg.q_filter and q_filter:
            return (q_demo > q_pi - margin).to(q_demo.dtype)
        return torch.ones_like(q_demo)

    def clone_columns(self, q_of, x: torch.Tensor, a_demo: torch.Tensor, pi: torch.Tensor,
                      q_demo: torch.Tensor, q_pi: torch.Tensor, q_filter: bool = True,
                      margin: torch.Tensor | float = 0.0) -> torch.Tensor:
        """(rows, action entries): 1 where an entry of a demonstration's action is cloned. The
        filter's decision per row (``filter_scope="action"``) or per part (``"parts"``: the pose
        part judged with pi's stiffness, the stiffness part with pi's pose; ``q_of`` evaluates
        the filter's critic on [x, a] rows), times the entries the cloning term covers."""
        c = self.cfg
        columns = self._cloned_columns(a_demo.shape[-1], a_demo.dtype)
        split = a_demo.shape[-1] - c.stiffness_dims
        if c.filter_scope == "action" or c.stiffness_dims == 0 or not (c.q_filter and q_filter):
            return self.clone_mask(q_demo, q_pi, q_filter, margin).unsqueeze(-1) * columns
        demo_pose = torch.cat([a_demo[:, :split], pi[:, split:]], dim=-1)
        demo_stiffness = torch.cat([pi[:, :split], a_demo[:, split:]], dim=-1)
        q_parts = q_of(torch.cat([torch.cat([x, demo_pose], dim=-1),
                                  torch.cat([x, demo_stiffness], dim=-1)]))
        n = a_demo.shape[0]
        keep_pose = self.clone_mask(q_parts[:n], q_pi, q_filter, margin)
        stiffness_margin = 0.0 if c.filter_margin == "td-error-pose" else margin
        keep_stiffness = self.clone_mask(q_parts[n:], q_pi, q_filter, stiffness_margin)
        keep = torch.cat([keep_pose.unsqueeze(-1).expand(n, split),
                          keep_stiffness.unsqueeze(-1).expand(n, c.stiffness_dims)], dim=-1)
        return keep * columns

    def q_term_scale(self, q_pi: torch.Tensor) -> torch.Tensor:
        """The factor of the actor's Q term: 1 (the paper's fixed weight), or with
        ``q_term="normalized"`` 1 / max(1, mean |Q(s, pi(s))|) of this batch (module docstring)."""
        if self.cfg.q_term == "normalized":
            return 1.0 / q_pi.abs().mean().clamp(min=1.0)
        return torch.ones((), dtype=q_pi.dtype)

    def _filter_margin(self, filter_loss: torch.Tensor) -> torch.Tensor | float:
        """The Q-filter's tolerance: the root of its critic's mean squared TD error on this batch
        with ``filter_margin="td-error"``, else 0."""
        return filter_loss.sqrt() if self.cfg.filter_margin != "none" else 0.0

    def _targets(self) -> list[nn.Module]:
        return [net for net in (self.actor_target, self.critic_target, self.critic2_target)
                if net is not None]

    def update_targets(self) -> None:
        w = 1.0 - self.cfg.polyak
        targets = [p for net in self._targets() for p in net.parameters()]
        with torch.no_grad():
            torch._foreach_lerp_(targets, self.actor_params + self.critic_params, w)
        self._refresh_stacks()

    def _refresh_stacks(self) -> None:
        for stack in self._stacks.values():
            stack.refresh()

    # -- checkpoint ------------------------------------------------------------------------
    def _networks(self) -> dict[str, nn.Module]:
        nets = {"actor": self.actor, "critic": self.critic, "actor_target": self.actor_target,
                "critic_target": self.critic_target, "critic2": self.critic2,
                "critic2_target": self.critic2_target}
        return {name: net for name, net in nets.items() if net is not None}

    def state_dict(self) -> dict:
        return {**{name: net.state_dict() for name, net in self._networks().items()},
                "actor_opt": self.actor_opt.state_dict(), "critic_opt": self.critic_opt.state_dict(),
                "o_norm": self.o_norm.state_dict(), "g_norm": self.g_norm.state_dict(),
                "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        for name, net in self._networks().items():
            net.load_state_dict(state[name])
        self.updates = int(state.get("updates", 0))   # checkpoints from before td3: no count
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.o_norm.load_state_dict(state["o_norm"])
        self.g_norm.load_state_dict(state["g_norm"])
        self._refresh_stacks()
        self._np_actor = None
