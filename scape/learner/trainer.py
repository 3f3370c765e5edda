"""The training loop: epochs x cycles, workers, the imitation regulator, metrics, checkpoints, resume.

One epoch = ``cycles`` x (1 exploration episode per worker, ``batches`` gradient steps, 1 target
update), then ``test_episodes`` deterministic evaluation episodes per worker (the reference
schedule: 20 x (1, 40, 1) + 10). Each gradient step draws ``batch_size`` (256) samples per
worker: half from the agent's replay, half for the cloning term (``workers``: N x each, one step
on the joined batch = the average of N workers' gradients, see ``AgentConfig.bc_scale``). The
**imitation regulator** (``_cloning_source``, decision in ``regulator``) decides where the
cloning half comes from: the demo buffer until the evaluations show overall success >= SR_ref,
the agent's own replay (self-imitation) from then on; the switch is irreversible, logged to
``events.log``, the progress output and the ``regulator_source`` column.

The run directory holds ``config.json``, ``metrics.csv`` (one row per epoch), TensorBoard events,
``checkpoint.pt`` (written atomically every epoch; tensors and plain containers only, so it loads
with ``torch.load(weights_only=True)``; RNG states included, so ``--resume`` continues exactly) and
``policy.pt`` (TorchScript, see ``export``).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch

from scape.demos.schema import PAPER_DEMOS, recording_suffix
from scape.demos.stiffness_search import FOUND
from scape.learner.ddpg_bc import (ALGORITHMS, DDPGBC, FILTER_CRITICS, FILTER_MARGINS,
                                   FILTER_SCOPES, Q_TERMS, AgentConfig)
from scape.learner.demo_data import DemoError, load_for_training, make_demo_file
from scape.learner.export import export_policy
from scape.learner.her_replay import EpisodeBuffer
from scape.learner.mlp_kernels import resolve_matmul_dtype
from scape.learner.policy_average import WeightAverage, first_averaged_epoch
from scape.learner.presets import METHODS, Method, Stage
from scape.learner.regulator import RULES, ImitationRegulator
from scape.learner.rollout import mean_metrics, reward_info_shapes
from scape.learner.workers import Workers, worker_rngs
from scape.tasks import DEFAULT_TASK, UnknownTaskError, get_task

CHECKPOINT_FORMAT = "scape-learner-checkpoint-1"
# Where self-imitation draws its cloning rows from once the regulator has switched: the whole
# replay (the paper's D_SIL), or only the episodes that ended in overall success.
SELF_IMITATION = ("replay", "successful")

METRIC_COLUMNS = [
    "epoch", "stage", "env_steps", "wall_time_s",
    "eval_task_success", "eval_safety_success", "eval_overall_success",
    "explore_task_success", "explore_safety_success", "explore_overall_success",
    "mean_q", "critic_loss", "actor_loss", "bc_filter_pass",
    "mean_force_est", "mean_force_true", "mean_k", "mean_k_lim",
    "explore_mean_force_true", "regulator_source", "grad_steps_per_s", "env_steps_per_s",
]


RANDOM_SCOPES = ("action", "stiffness")   # what exploration's random actions draw


class TrainError(Exception):
    """A problem with the user's input (unknown env or method, bad files): one-line message."""


@dataclass
class TrainConfig:
    env: str = DEFAULT_TASK
    method: str = "scape"
    seed: int = 0
    steps: int = 0                  # exploration env steps per stage (epochs = steps // (cycles*T));
                                    # 0: the task's default (the authors' per-worker budget)
    epochs: int = 0                 # > 0 overrides steps
    cycles: int = 20
    batches: int = 40
    test_episodes: int = 10
    batch_size: int = 256           # rows per gradient step and worker; half are cloning rows
    n_demos: int = PAPER_DEMOS      # demonstration episodes cloned
    demos: str = ""                 # demonstration file; made there when absent
    buffer_size: int = 1_000_000
    replay_k: int = 4               # HER: relabelled goals per real goal (p = 1 - 1/(1 + k))
    threads: int = 1
    device: str = "cpu"
    matmul_dtype: str = "auto"      # auto: bfloat16 where the CPU has AMX, else float32
    compile: bool = False           # torch.compile the gradient step (scape-train turns it on)
    hidden: int = 256               # width of the 3 hidden layers (the paper's 256; tests use less)
    workers: int = 1                # exploration workers (the authors' 8 MPI workers: 8)
    regulator: str = "wilson"       # imitation regulator rule: wilson | latest (the authors') | never
    regulator_episodes: int = 30    # wilson: test episodes the decision pools at least
    algorithm: str = "ddpg"         # actor-critic: ddpg (the paper's) | td3 (ddpg_bc)
    env_kwargs: dict = field(default_factory=dict)  # the env's options (scape.tasks.env_options)
    # Method options beyond the paper (docs/learner.md, Method options):
    demo_stiffness: float = 0.0     # > 0: demos made by the run are the script at k = K k_max
    clone_stiffness: bool = True    # False: the cloning term leaves out the stiffness entries
    self_imitation: str = "replay"  # after the regulator's switch: replay | successful episodes
    pretrain_steps: int = 0         # > 0: gradient steps on the demos alone before exploring
    filter_critic: str = "first"    # td3: the critic the Q-filter asks (first | second)
    filter_margin: str = "none"     # the Q-filter's tolerance: none | td-error
    save_every: int = 0             # > 0: also keep policy_epochE.pt every this many epochs
    policy_average: float = 0.0     # > 0: policy.pt averages the actor over this end fraction of a stage
    demo_rungs: int = 1             # > 1: position demos replayed on a ladder of this many stiffnesses
    filter_scope: str = "action"    # the Q-filter decides per action | per part (pose, stiffness)
    stiffness_noise: float = 0.0    # > 0: exploration noise std on the stiffness entries
    q_term: str = "fixed"           # the actor's Q-term weight: fixed (the paper's) | normalized
    random_scope: str = "action"    # exploration's random actions: the whole action | stiffness
    random_eps: float | None = None  # share of random actions; None: the stage's (the paper's)
    find_demo_stiffness: bool = False   # demos made by the run are the script at the stiffness
                                        # scape.demos.stiffness_search finds
    demo_uncertainties: bool = False    # demos made by the run are recorded with the env's
                                        # uncertainties on, as the policy trains and is evaluated

    @property
    def demo_recording(self) -> float | str | None:
        """How the run's demonstrations hold their stiffness: ``"found"`` (the search), a given
        K, or None (position control, the paper's augmentation or the ladder)."""
        if self.find_demo_stiffness:
            return FOUND
        return self.demo_stiffness if self.demo_stiffness > 0 else None

    @property
    def demo_batch(self) -> int:
        """Cloning rows of a gradient step's batch (per worker), where the method clones: half,
        the authors' 128 of 256."""
        return self.batch_size // 2

    @classmethod
    def of_run(cls, run_dir: str | os.PathLike) -> "TrainConfig":
        """The configuration stored in a run directory's config.json; TrainError when there is
        none or it is damaged."""
        cfg_file = Path(run_dir) / "config.json"
        if not cfg_file.is_file():
            raise TrainError(f"{run_dir} holds no run (no config.json)")
        try:
            return cls.from_dict(json.loads(cfg_file.read_text())["train"])
        except (ValueError, KeyError, TypeError):
            raise TrainError(f"{cfg_file} is damaged; start a new run") from None

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in names}
        values.setdefault("matmul_dtype", "float32")   # runs stored before the option had float32
        values.setdefault("regulator", "latest")       # ... and before the Wilson rule, 'latest'
        values.setdefault("demo_rungs", 1)             # ... and before the ladder, the paper's
        values.setdefault("filter_scope", "action")    # ... and before per-part filtering
        return cls(**values)

    def check(self) -> None:
        """One-line TrainError naming the scape-train option of the first bad number."""
        rules = (("--steps", self.steps, 0, "0 (the task's default) or more"),
                 ("--epochs", self.epochs, 0, "0 (use --steps) or more"),
                 ("--cycles", self.cycles, 1, "at least 1"),
                 ("--batches", self.batches, 0, "0 or more"),
                 ("--batch-size", self.batch_size, 2, "at least 2"),
                 ("--test-episodes", self.test_episodes, 1, "at least 1"),
                 ("--threads", self.threads, 1, "at least 1"),
                 ("--workers", self.workers, 1, "at least 1"),
                 ("--regulator-episodes", self.regulator_episodes, 1, "at least 1"),
                 ("--pretrain-steps", self.pretrain_steps, 0, "0 (none) or more"),
                 ("--save-every", self.save_every, 0, "0 (none) or more"),
                 ("--replay-k", self.replay_k, 0, "0 (no relabelling) or more"),
                 ("--demo-rungs", self.demo_rungs, 1, "at least 1"))
        for option, value, lowest, what in rules:
            if value < lowest:
                raise TrainError(f"{option} must be {what}, got {value}")
        if self.regulator not in RULES:
            raise TrainError(f"--regulator must be one of {', '.join(RULES)}, got '{self.regulator}'")
        if not 0.0 <= self.policy_average <= 1.0:
            raise TrainError(f"--policy-average must be in [0, 1], got {self.policy_average}")
        if self.random_eps is not None and not 0.0 <= self.random_eps <= 1.0:
            raise TrainError(f"--random-eps must be in [0, 1], got {self.random_eps:g}")
        if not 0.0 <= self.stiffness_noise <= 1.0:
            raise TrainError(f"--stiffness-noise must be in [0, 1], got {self.stiffness_noise:g}")
        if self.self_imitation not in SELF_IMITATION:
            raise TrainError(f"--self-imitation must be one of {', '.join(SELF_IMITATION)}, "
                             f"got '{self.self_imitation}'")
        if not (0.0 <= self.demo_stiffness <= 1.0):
            raise TrainError(f"--demo-stiffness must be in (0, 1] (a fraction of k_max), "
                             f"got {self.demo_stiffness:g}")
        if self.algorithm not in ALGORITHMS:
            raise TrainError(f"--algorithm must be one of {', '.join(ALGORITHMS)}, "
                             f"got '{self.algorithm}'")
        if self.filter_critic not in FILTER_CRITICS:
            raise TrainError(f"--q-filter-critic must be one of {', '.join(FILTER_CRITICS)}, "
                             f"got '{self.filter_critic}'")
        if self.filter_critic == "second" and self.algorithm != "td3":
            raise TrainError("--q-filter-critic second asks td3's second critic; add "
                             "--algorithm td3")
        if self.filter_margin not in FILTER_MARGINS:
            raise TrainError(f"--q-filter-margin must be one of {', '.join(FILTER_MARGINS)}, "
                             f"got '{self.filter_margin}'")
        if self.random_scope not in RANDOM_SCOPES:
            raise TrainError(f"--random-scope must be one of {', '.join(RANDOM_SCOPES)}, "
                             f"got '{self.random_scope}'")
        if self.q_term not in Q_TERMS:
            raise TrainError(f"--q-term must be one of {', '.join(Q_TERMS)}, got '{self.q_term}'")
        if self.filter_scope not in FILTER_SCOPES:
            raise TrainError(f"--q-filter-scope must be one of {', '.join(FILTER_SCOPES)}, "
                             f"got '{self.filter_scope}'")


def check_method_options(cfg: TrainConfig, method: Method) -> None:
    """Refuse a method option that does not apply to ``method`` (one-line TrainError)."""
    stages = method.stages
    cloning_stiffness = [s for s in stages if s.uses_demos and s.control == "stiffness"]
    if not cfg.clone_stiffness and not cloning_stiffness:
        raise TrainError(f"--no-stiffness-cloning applies to methods that clone stiffness-"
                         f"control demonstrations, not '{method.name}'")
    held = "--demo-stiffness found" if cfg.find_demo_stiffness else "--demo-stiffness"
    if cfg.demo_recording is not None and (
            not cloning_stiffness or any(s.uses_demos and s.control != "stiffness" for s in stages)):
        raise TrainError(f"{held} records stiffness-control demonstrations; method "
                         f"'{method.name}' does not clone them")
    filtered = any(s.uses_demos and s.q_filter for s in stages)
    if cfg.filter_critic != "first" and not filtered:
        raise TrainError(f"--q-filter-critic applies to methods with the Q-filter, not "
                         f"'{method.name}'")
    if cfg.filter_margin != "none" and not filtered:
        raise TrainError(f"--q-filter-margin applies to methods with the Q-filter, not "
                         f"'{method.name}'")
    if cfg.filter_scope != "action" and not any(s.q_filter for s in cloning_stiffness):
        raise TrainError(f"--q-filter-scope parts applies to methods that Q-filter stiffness-"
                         f"control demonstrations, not '{method.name}'")
    if cfg.demo_rungs > 1 and not any(s.demos == "augmented" for s in stages):
        raise TrainError(f"--demo-rungs replays position-control demonstrations in stiffness "
                         f"control; method '{method.name}' does not clone them")
    if cfg.filter_margin == "td-error-pose" and cfg.filter_scope != "parts":
        raise TrainError("--q-filter-margin td-error-pose gives the margin to the pose part's "
                         "decision: add --q-filter-scope parts")
    if cfg.find_demo_stiffness and cfg.demo_stiffness > 0:
        raise TrainError("--demo-stiffness is found or a given K, not both")
    if cfg.demo_recording is not None and cfg.demo_rungs > 1:
        raise TrainError(f"{held} records the script at one held stiffness; the ladder "
                         "(--demo-rungs) replays position-control demonstrations: give one of them")
    stiffness_control = any(s.control == "stiffness" for s in stages)
    if cfg.random_scope == "stiffness" and not stiffness_control:
        raise TrainError(f"--random-scope stiffness draws the stiffness entries; method "
                         f"'{method.name}' has none")
    if cfg.stiffness_noise > 0 and not stiffness_control:
        raise TrainError(f"--stiffness-noise explores the stiffness entries; method "
                         f"'{method.name}' has none")
    if cfg.demo_uncertainties and not any(s.uses_demos for s in stages):
        raise TrainError(f"--demo-uncertainties records demonstrations; method '{method.name}' "
                         "has none")
    if cfg.n_demos != PAPER_DEMOS and not any(s.uses_demos for s in stages):
        raise TrainError(f"--n-demos applies to methods that clone demonstrations; method "
                         f"'{method.name}' has none")
    if cfg.pretrain_steps > 0 and not stages[0].uses_demos:
        raise TrainError(f"--pretrain-steps trains on the demonstrations; method '{method.name}' "
                         "has none")
    if cfg.self_imitation != "replay" and (cfg.regulator == "never"
                                            or not any(s.regulator for s in stages)):
        raise TrainError(f"--self-imitation {cfg.self_imitation} needs the imitation regulator "
                         f"(method '{method.name}', --regulator {cfg.regulator})")


def demo_path(cfg: TrainConfig) -> Path:
    """The run's demonstration file: --demos, else ``demos/<env>_position.npz`` for the paper's
    demonstrations, with the run's demo stiffness, number of demonstrations and env options in
    the name where they change what is recorded (``demos/block_position_k0.4_n100.npz``), so runs
    of another configuration never share it."""
    if cfg.demos:
        return Path(cfg.demos)
    recorded = recording_suffix(cfg.demo_recording, cfg.n_demos, cfg.demo_uncertainties)
    options = "".join(f"_{k}-{str(v).lower()}" for k, v in sorted(cfg.env_kwargs.items()))
    return Path("demos") / f"{cfg.env}_position{recorded}{options}.npz"


def method_options_fit(cfg: TrainConfig, method: Method) -> bool:
    try:
        check_method_options(cfg, method)
    except TrainError:
        return False
    return True


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | os.PathLike) -> dict:
    path = Path(path)
    if not path.is_file():
        raise TrainError(f"no checkpoint at {path}; start a new run without --resume")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - corrupt or foreign file
        raise TrainError(f"checkpoint {path} is unreadable ({type(error).__name__}); "
                         "delete it and start a new run") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise TrainError(f"{path} is not a SCAPE learner checkpoint")
    return state


def _regulator_history(state: dict, episodes: int) -> list:
    """The regulator's evaluations from a checkpoint; checkpoints from before the Wilson rule hold
    only the latest evaluation's success rate (all the authors' rule needs)."""
    if "regulator_history" in state:
        return state["regulator_history"]
    return [[round(float(state["latest_eval_overall"]) * episodes), episodes]]


def _episode_length(env, task_name: str) -> int:
    if env.spec is not None and env.spec.max_episode_steps:
        return int(env.spec.max_episode_steps)
    wrapper = env
    while wrapper is not None:
        steps = getattr(wrapper, "_max_episode_steps", None)
        if steps:
            return int(steps)
        wrapper = getattr(wrapper, "env", None)
    raise TrainError(f"env '{task_name}' has no time limit; the learner needs fixed-length episodes")


class Trainer:
    def __init__(self, run_dir: str | os.PathLike, config: TrainConfig, progress: bool = True,
                 resume: bool = False):
        self.run_dir = Path(run_dir)
        self.cfg = config
        self.progress = progress
        try:
            self.spec = get_task(config.env)
        except UnknownTaskError as error:
            raise TrainError(str(error)) from None
        if config.method not in METHODS:
            raise TrainError(f"unknown method '{config.method}'; choose one of: "
                             f"{', '.join(METHODS)}")
        if config.device != "cpu":
            raise TrainError(f"device '{config.device}' is not supported; the learner runs on the "
                             "CPU (--device cpu): its small networks are fastest there")
        try:
            config.matmul_dtype = resolve_matmul_dtype(config.matmul_dtype)
        except ValueError as error:
            raise TrainError(str(error)) from None
        config.check()
        self.method: Method = METHODS[config.method]
        check_method_options(config, self.method)
        self._check_env_kwargs()
        torch.set_num_threads(max(1, int(config.threads)))
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.ckpt_path = self.run_dir / "checkpoint.pt"
        self._resume_state = load_checkpoint(self.ckpt_path) if resume else None
        if not resume and self.ckpt_path.exists():
            raise TrainError(f"{self.run_dir} already holds a run; use --resume or another --out")

        self.rng = np.random.default_rng(config.seed)
        self.worker_rngs = worker_rngs(config.seed, self.rng, config.workers)
        torch.manual_seed(config.seed)
        self.stage_index = 0
        self.epoch_in_stage = 0
        self.epoch = 0
        self.env_steps = 0
        self.wall_time = 0.0
        self.regulator_source = "demo"
        if self._resume_state is not None:
            s = self._resume_state
            self.stage_index, self.epoch_in_stage = int(s["stage"]), int(s["epoch_in_stage"])
            self.epoch, self.env_steps = int(s["epoch"]), int(s["env_steps"])
            self.wall_time = float(s["wall_time_s"])
            self.regulator_source = str(s["regulator_source"])
            if len(s.get("worker_rngs", [])) != config.workers - 1:
                raise TrainError(f"the checkpoint in {self.run_dir} was written with "
                                 f"{len(s.get('worker_rngs', [])) + 1} workers, not {config.workers}")
        else:
            (self.run_dir / "config.json").write_text(json.dumps(
                {"train": asdict(config), "method": self.method.to_dict(),
                 "env": {"name": self.spec.name, "gym_id": self.spec.gym_id,
                         "sr_ref": self.spec.sr_ref}}, indent=2))

    @classmethod
    def restore(cls, run_dir: str | os.PathLike) -> "Trainer":
        """The run in ``run_dir`` as its last checkpoint left it, its current stage set up
        (networks, normalisers, buffers, RNG states): for analyses of a finished or stopped run.
        Raises TrainError when the directory holds no run."""
        trainer = cls(run_dir, TrainConfig.of_run(run_dir), progress=False, resume=True)
        trainer._setup_stage()
        return trainer

    def _check_env_kwargs(self) -> None:
        from scape.tasks.env_options import EnvOptionError, check_env_kwargs

        if not self.cfg.env_kwargs:
            return
        try:
            check_env_kwargs(self.spec, self.cfg.env_kwargs, self.method.stages[0].control)
        except EnvOptionError as error:
            raise TrainError(str(error)) from None

    # -- stage setup -----------------------------------------------------------------------
    @property
    def stage(self) -> Stage:
        return self.method.stages[self.stage_index]

    def _setup_stage(self) -> None:
        """The current stage's envs, agent, buffers and regulator; from the checkpoint when
        resuming inside this stage."""
        dims = self._make_envs()
        self._make_agent(*dims)
        resume = (self._resume_state is not None
                  and int(self._resume_state["stage"]) == self.stage_index)
        self._make_buffers(*dims, load_demos=not resume)
        self.average = WeightAverage()
        self.regulator = ImitationRegulator(self.spec.sr_ref, self.cfg.regulator,
                                            self.cfg.regulator_episodes)
        if not self.stage.uses_demos:
            self.regulator_source = "none"
        elif not resume:
            self.regulator_source = "demo"
        if resume:
            self._restore(self._resume_state)
            self._resume_state = None
        self.metadata = self._metadata(*dims)
        self.exploration = self._exploration()

    def _make_envs(self) -> tuple[int, int, int]:
        """One env per worker; the episode length, reward and info layout from a first step.
        Returns (obs_dim, goal_dim, action_dim)."""
        stage, cfg = self.stage, self.cfg
        try:
            envs = [self.spec.make(stage.control, stage.force_penalty, **cfg.env_kwargs)
                    for _ in range(cfg.workers)]
        except (ImportError, ModuleNotFoundError) as error:
            raise TrainError(f"env '{self.spec.name}' is not available ({error})") from None
        except NotImplementedError as error:
            raise TrainError(str(error)) from None
        self.workers = Workers(envs, self.worker_rngs)
        self.env = envs[0]
        self.reward_fn = self.env.unwrapped.compute_reward
        self.T = _episode_length(self.env, self.spec.name)
        obs, _ = self.env.reset(seed=cfg.seed)
        obs2, _, _, _, info = self.env.step(np.zeros(self.env.action_space.shape, np.float32))
        self.info_shapes = reward_info_shapes(self.reward_fn, obs2["achieved_goal"],
                                              obs2["desired_goal"], info)
        self.k_max = float(np.asarray(info.get("k_max", self.spec.k_max)))
        self.future_p = 1.0 - 1.0 / (1.0 + cfg.replay_k)
        self.epochs_per_stage = cfg.epochs if cfg.epochs > 0 else max(
            1, (cfg.steps or self.spec.steps) // (cfg.cycles * self.T))
        return (obs["observation"].shape[-1], obs["desired_goal"].shape[-1],
                self.env.action_space.shape[-1])

    def _make_agent(self, obs_dim: int, goal_dim: int, action_dim: int) -> None:
        """The stage's agent; the hybrid's second stage acts on top of the first's policy."""
        stage, cfg = self.stage, self.cfg
        base = None
        base_action_dim = base_obs_dim = 0
        if stage.frozen_base:
            base_path = self.run_dir / f"stage{self.stage_index}_policy.pt"
            base = torch.jit.load(str(base_path))
            meta = json.loads(base.metadata_json)
            base_action_dim, base_obs_dim = int(meta["action_dim"]), int(meta["obs_dim"])
            if base_obs_dim != obs_dim - 2 or base_action_dim != action_dim - 2:
                raise TrainError("the stage-1 policy does not fit the stiffness env's layout")
        acfg = AgentConfig(obs_dim=obs_dim, goal_dim=goal_dim, action_dim=action_dim, T=self.T,
                           hidden=cfg.hidden,
                           q_weight=0.001 if stage.uses_demos else 1.0,
                           q_filter=stage.q_filter, base_action_dim=base_action_dim,
                           base_obs_dim=base_obs_dim, matmul_dtype=cfg.matmul_dtype,
                           compile=cfg.compile and base is None, workers=cfg.workers,
                           cloning_rows=cfg.demo_batch,
                           algorithm=cfg.algorithm, filter_critic=cfg.filter_critic,
                           filter_margin=cfg.filter_margin, filter_scope=cfg.filter_scope,
                           stiffness_dims=2 if stage.control == "stiffness" else 0,
                           q_term=cfg.q_term,
                           cloned_dims=0 if cfg.clone_stiffness or stage.control != "stiffness"
                           else action_dim - 2)
        self.agent = DDPGBC(acfg, base_policy=base)

    def _make_buffers(self, obs_dim: int, goal_dim: int, action_dim: int, load_demos: bool) -> None:
        """The replay, and where the stage clones: the demonstrations (read from their file
        unless a checkpoint brings them) and, for self-imitation of successes, their buffer."""
        stage, cfg = self.stage, self.cfg
        self.buffer = EpisodeBuffer(self.T, obs_dim, goal_dim, action_dim, cfg.buffer_size,
                                    self.info_shapes)
        self.demo_buffer = self.success_buffer = None
        if stage.uses_demos and cfg.self_imitation == "successful":
            self.success_buffer = EpisodeBuffer(self.T, obs_dim, goal_dim, action_dim,
                                                cfg.buffer_size, self.info_shapes)
        if stage.uses_demos:
            self.demo_buffer = EpisodeBuffer(self.T, obs_dim, goal_dim, action_dim,
                                             self._demo_episodes() * self.T, self.info_shapes)
            if load_demos:
                self._load_demos(obs_dim, action_dim)

    def _restore(self, s: dict) -> None:
        """Weights, buffers, RNG states and the regulator's history from a checkpoint."""
        self.agent.load_state_dict(s["agent"])
        self.buffer.load_state_dict(s["buffer"])
        if self.demo_buffer is not None:
            self.demo_buffer.load_state_dict(s["demo_buffer"])
        if self.success_buffer is not None:
            self.success_buffer.load_state_dict(s["success_buffer"])
        self.rng.bit_generator.state = s["rng"]
        for rng, state in zip(self.worker_rngs[1:], s.get("worker_rngs", [])):
            rng.bit_generator.state = state
        episodes = self.cfg.test_episodes * self.cfg.workers
        self.regulator.load_state_dict(_regulator_history(s, episodes))
        if s.get("policy_average"):
            self.average.load_state_dict(s["policy_average"])
        torch.set_rng_state(s["torch_rng"])

    def _replays_on_ladder(self) -> bool:
        """Whether this stage's demonstrations are position-control ones replayed on the ladder."""
        return self.stage.demos == "augmented" and self.cfg.demo_rungs > 1   # not with a held k

    def _demo_episodes(self) -> int:
        """Episodes the demo buffer holds: every demonstration once per rung of the ladder."""
        return self.cfg.n_demos * (self.cfg.demo_rungs if self._replays_on_ladder() else 1)

    def _load_demos(self, obs_dim: int, action_dim: int) -> None:
        from scape.tasks.env_options import effective_env_kwargs

        path, cfg = demo_path(self.cfg), self.cfg
        held = cfg.demo_recording
        if not path.exists():
            what = ("" if held is None else " at the stiffness a search of the ladder finds"
                    if held == FOUND else f" at k = {held:g} k_max")
            what += " with the env's uncertainties on" if cfg.demo_uncertainties else ""
            self._say(f"making {cfg.n_demos} demonstrations{what} into {path}")
            try:
                make_demo_file(self.spec, cfg.n_demos, path, cfg.env_kwargs, held,
                               uncertainties=cfg.demo_uncertainties)
            except DemoError as error:
                raise TrainError(str(error)) from None
        laddered = self._replays_on_ladder()
        if laddered:
            self._say(f"replaying {cfg.n_demos} demonstrations on a ladder of {cfg.demo_rungs} "
                      "held stiffnesses")
        try:
            demos = load_for_training(
                path, augment=self.stage.demos == "augmented",
                required_env_kwargs={**self.spec.demo_env_kwargs, **cfg.env_kwargs},
                env_defaults=effective_env_kwargs(self.spec, {}), held_stiffness=held,
                uncertainties=cfg.demo_uncertainties,
                env_version=getattr(self.env.unwrapped, "env_version", None), episodes=cfg.n_demos,
                rungs=cfg.demo_rungs if laddered else 1, dims=(obs_dim, action_dim))
        except DemoError as error:
            raise TrainError(str(error)) from None
        if held == FOUND:
            self._say(f"demonstrations at k = {demos['metadata']['held_stiffness']:.3g} k_max: the "
                      "stiffest rung of the ladder at which every scripted episode is safe")
        if demos["action"].shape[1] != self.T:
            raise TrainError(f"demonstrations {path} have {demos['action'].shape[1]} steps per "
                             f"episode, the env {self.T}")
        missing = set(self.info_shapes) - set(demos["info"])
        if missing:
            raise TrainError(f"demonstrations {path} lack per-step info {sorted(missing)} that "
                             "the reward needs; remake them")
        demos["info"] = {k: demos["info"][k].reshape(demos["action"].shape[:2] + shape)
                         for k, shape in self.info_shapes.items()}
        sel = {k: demos[k] for k in ("observation", "achieved_goal", "desired_goal", "action")}
        sel["info"] = demos["info"]
        n = len(sel["observation"])
        self.demo_buffer.store_many(sel)
        for j in range(n):                                            # normalisers see the demos
            self._update_normalizers({k: sel[k][j] for k in ("observation", "achieved_goal",
                                                             "desired_goal")})

    def _metadata(self, obs_dim: int, goal_dim: int, action_dim: int) -> dict:
        import scape

        env = self.env.unwrapped

        def layout(attribute: str, prefix: str, size: int) -> list[str]:
            """The env's labels (``observation_labels``, ...) or ``prefix[i]``."""
            value = getattr(env, attribute, None)
            if value is not None and len(value) == size:
                return list(value)
            return [f"{prefix}[{i}]" for i in range(size)]

        return {"env": self.spec.name, "env_id": self.spec.gym_id, "env_version": self.spec.version,
                "scape_version": getattr(scape, "__version__", ""), "control": self.stage.control,
                "method": self.method.name, "stage": self.stage_index + 1,
                "obs_dim": obs_dim, "goal_dim": goal_dim, "action_dim": action_dim,
                "obs_layout": layout("observation_labels", "obs", obs_dim),
                "goal_layout": layout("goal_labels", "goal", goal_dim),
                "action_layout": layout("action_labels", "action", action_dim),
                "k_max": self.k_max, "T": self.T, "dt": float(getattr(env, "dt", float("nan"))),
                "seed": self.cfg.seed, "uncertainties": True, "env_kwargs": dict(self.cfg.env_kwargs)}

    # -- pieces of an epoch -----------------------------------------------------------------
    def _update_normalizers(self, episode: dict) -> None:
        self.agent.o_norm.update(episode["observation"])
        goals = EpisodeBuffer.relabelled_goals(self.buffer, episode, self.rng, self.future_p)
        self.agent.g_norm.update(goals)
        self.agent.invalidate_cache()

    def _cloning_source(self) -> EpisodeBuffer:
        """The imitation regulator: demos below SR_ref, the agent's own replay from then on."""
        if self.stage.regulator and self.regulator_source == "demo" and self.regulator.reached():
            self.regulator_source = "replay"
            msg = (f"epoch {self.epoch}: imitation regulator switched to self-imitation "
                   f"({self.regulator.describe()})")
            with open(self.run_dir / "events.log", "a") as f:
                f.write(msg + "\n")
            self._say(msg)
        if self.regulator_source == "demo":
            return self.demo_buffer
        if self.success_buffer is not None:   # --self-imitation successful
            return self.success_buffer if self.success_buffer.n_transitions else self.demo_buffer
        return self.buffer

    def _gradient_step(self) -> None:
        """One step on the workers' batches side by side: N x (replay rows + cloning rows)."""
        cfg, n = self.cfg, self.cfg.workers
        if self.demo_buffer is not None:
            source = self._cloning_source()
            main = self.buffer.sample(n * (cfg.batch_size - cfg.demo_batch), self.rng,
                                      self.reward_fn, self.future_p)
            clone = source.sample(n * cfg.demo_batch, self.rng, self.reward_fn, self.future_p)
            batch = {k: torch.from_numpy(np.concatenate([main[k], clone[k]])) for k in main}
            n_bc = n * cfg.demo_batch
        else:
            main = self.buffer.sample(n * cfg.batch_size, self.rng, self.reward_fn, self.future_p)
            batch = {k: torch.from_numpy(v) for k, v in main.items()}
            n_bc = 0
        self.agent.update(batch["o"], batch["g"], batch["o2"], batch["u"], batch["r"], n_bc)

    def _pretrain(self) -> None:
        """--pretrain-steps: gradient steps on the demonstrations alone before the stage's first
        exploration episode, so that exploration starts from the cloned policy and a critic that
        has seen the demonstrations' returns (DQfD's pre-training phase, Hester et al. 2018). The
        whole batch is drawn from the demo buffer (HER-relabelled), every cloning row is cloned
        (a Q-filter judged by an untrained critic would only be noise), and the targets follow
        every --batches steps, as in a cycle."""
        cfg, n = self.cfg, self.cfg.workers
        self._say(f"pre-training on the demonstrations: {cfg.pretrain_steps} gradient steps")
        for step in range(1, cfg.pretrain_steps + 1):
            rows = self.demo_buffer.sample(n * cfg.batch_size, self.rng, self.reward_fn,
                                           self.future_p)
            batch = {k: torch.from_numpy(v) for k, v in rows.items()}
            self.agent.update(batch["o"], batch["g"], batch["o2"], batch["u"], batch["r"],
                              n * cfg.demo_batch, q_filter=False)
            if step % max(cfg.batches, 1) == 0 or step == cfg.pretrain_steps:
                self.agent.update_targets()
        stats = self.agent.pop_stats()
        msg = (f"epoch {self.epoch}: pre-trained on the demonstrations, {cfg.pretrain_steps} "
               f"gradient steps (mean Q {stats['mean_q']:.2f}, critic loss "
               f"{stats['critic_loss']:.4f}, actor loss {stats['actor_loss']:.4f})")
        with open(self.run_dir / "events.log", "a") as f:
            f.write(msg + "\n")
        self._say(msg)

    def _exploration(self) -> tuple[float | np.ndarray, float, int]:
        """The stage's exploration as ``DDPGBC.act`` takes it: the Gaussian std (the stage's on
        every entry, or with --stiffness-noise that std on the stiffness entries [a_k, a_klim]),
        the share of random actions (the stage's, or --random-eps), and how many last entries
        they draw (0: all; with --random-scope stiffness the stiffness entries)."""
        st, dims = self.stage, self.agent.cfg.stiffness_dims
        noise: float | np.ndarray = st.noise_eps
        if self.cfg.stiffness_noise > 0.0 and dims > 0:
            noise = np.full(self.agent.cfg.action_dim - self.agent.cfg.base_action_dim, st.noise_eps)
            noise[-dims:] = self.cfg.stiffness_noise
        random_eps = st.random_eps if self.cfg.random_eps is None else self.cfg.random_eps
        return noise, random_eps, dims if self.cfg.random_scope == "stiffness" else 0

    def _explore_policy(self, o, g, rng: np.random.Generator):
        return self.agent.act(o, g, rng, *self.exploration)

    def _greedy_policy(self, o, g, rng: np.random.Generator):
        return self.agent.act(o, g, rng)

    def run_epoch(self) -> dict:
        cfg, t0 = self.cfg, time.perf_counter()
        explore, grad_time = [], 0.0
        for _ in range(cfg.cycles):
            for episode, m in self.workers.run(self._explore_policy, self.T, self.info_shapes):
                self.buffer.store(episode)
                if self.success_buffer is not None and m["overall_success"]:
                    self.success_buffer.store(episode)
                self._update_normalizers(episode)
                explore.append(m)
            self.env_steps += self.T                      # per worker, as the authors count
            tg = time.perf_counter()
            for _ in range(cfg.batches):
                self._gradient_step()
            self.agent.update_targets()
            grad_time += time.perf_counter() - tg
        evals = [m for _, m in self.workers.run(self._greedy_policy, self.T, self.info_shapes,
                                                 cfg.test_episodes)]
        ev, ex = mean_metrics(evals, "eval_"), mean_metrics(explore, "explore_")
        self.regulator.record(sum(int(m["overall_success"]) for m in evals), len(evals))
        if self.stage.regulator and self.demo_buffer is not None:
            self._cloning_source()   # switch now if reached, so the row shows the new state
        stats = self.agent.pop_stats()
        dt = time.perf_counter() - t0
        self.wall_time += dt
        self.epoch += 1
        self.epoch_in_stage += 1
        row = {"epoch": self.epoch, "stage": self.stage_index + 1, "env_steps": self.env_steps,
               "wall_time_s": round(self.wall_time, 3),
               **{k: ev[k] for k in ("eval_task_success", "eval_safety_success",
                                     "eval_overall_success")},
               **{k: ex[k] for k in ("explore_task_success", "explore_safety_success",
                                     "explore_overall_success")},
               **stats,
               "mean_force_est": ev["eval_mean_force_est"], "mean_force_true": ev["eval_mean_force_true"],
               "mean_k": ev["eval_mean_k"], "mean_k_lim": ev["eval_mean_k_lim"],
               "explore_mean_force_true": ex["explore_mean_force_true"],
               "regulator_source": self.regulator_source,
               "grad_steps_per_s": cfg.cycles * cfg.batches / max(grad_time, 1e-9),
               "env_steps_per_s": cfg.workers * (cfg.cycles + cfg.test_episodes) * self.T
               / max(dt - grad_time, 1e-9)}
        return row

    # -- outputs ----------------------------------------------------------------------------
    def _say(self, msg: str) -> None:
        if self.progress:
            from tqdm import tqdm
            tqdm.write(msg)

    def _write_metrics(self, row: dict) -> None:
        path = self.run_dir / "metrics.csv"
        new = not path.exists()
        with open(path, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_COLUMNS)
            if new:
                writer.writeheader()
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()
                             if k in METRIC_COLUMNS})
        for key, value in row.items():
            if key == "regulator_source":
                self.writer.add_scalar("regulator/self_imitation", float(value == "replay"), row["epoch"])
            elif isinstance(value, (int, float)) and key != "epoch" and math.isfinite(value):
                group = key.split("_")[0] if key.startswith(("eval_", "explore_")) else "train"
                self.writer.add_scalar(f"{group}/{key}", value, row["epoch"])
        self.writer.flush()

    def _truncate_metrics(self) -> None:
        path = self.run_dir / "metrics.csv"
        if not path.exists():
            return
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["epoch"]) <= self.epoch]
        with open(path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)

    def _average_actor(self) -> None:
        """--policy-average F: the actor of this epoch enters the average if it is one of the
        stage's last ceil(F x epochs)."""
        if self.epoch_in_stage >= first_averaged_epoch(self.cfg.policy_average, self.epochs_per_stage):
            self.average.add(self.agent.actor.body)

    def _export_policies(self) -> None:
        """policy.pt after every epoch (with --policy-average, the average once it has begun, and
        the actor itself as policy_latest.pt); with --save-every N also a kept policy_epochE.pt of
        the actor every N epochs (the authors' policy_save_interval), so one run measures several
        budgets."""
        export_policy(self.agent, self.metadata, self.run_dir / "policy.pt", self.average.mean())
        if self.cfg.policy_average > 0:
            export_policy(self.agent, self.metadata, self.run_dir / "policy_latest.pt")
        if self.cfg.save_every and self.epoch % self.cfg.save_every == 0:
            export_policy(self.agent, self.metadata, self.run_dir / f"policy_epoch{self.epoch}.pt")

    def save_checkpoint(self) -> None:
        state = {"format": CHECKPOINT_FORMAT, "stage": self.stage_index,
                 "epoch_in_stage": self.epoch_in_stage, "epoch": self.epoch,
                 "env_steps": self.env_steps, "wall_time_s": self.wall_time,
                 "regulator_source": self.regulator_source,
                 "regulator_history": self.regulator.state_dict(),
                 "agent": self.agent.state_dict(), "buffer": self.buffer.state_dict(),
                 "demo_buffer": self.demo_buffer.state_dict() if self.demo_buffer else None,
                 "success_buffer": self.success_buffer.state_dict() if self.success_buffer else None,
                 "rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                 "worker_rngs": [r.bit_generator.state for r in self.worker_rngs[1:]],
                 "policy_average": self.average.state_dict(),
                 "config": asdict(self.cfg)}
        buffer = io.BytesIO()
        torch.save(state, buffer)
        _atomic_write_bytes(self.ckpt_path, buffer.getvalue())

    # -- the loop ---------------------------------------------------------------------------
    def train(self) -> dict:
        from torch.utils.tensorboard import SummaryWriter

        self._truncate_metrics()
        self.writer = SummaryWriter(str(self.run_dir), purge_step=self.epoch + 1 if self.epoch else None)
        last_row: dict = {}
        bar = None
        try:
            while self.stage_index < len(self.method.stages):
                self._setup_stage()
                if self.epoch_in_stage == 0 and self.demo_buffer is not None \
                        and self.cfg.pretrain_steps > 0:
                    self._pretrain()
                total = self.epoch + (self.epochs_per_stage - self.epoch_in_stage) + \
                    self.epochs_per_stage * (len(self.method.stages) - 1 - self.stage_index)
                if self.progress and bar is None:
                    from tqdm import tqdm
                    bar = tqdm(total=total, initial=self.epoch, unit="epoch", dynamic_ncols=True)
                while self.epoch_in_stage < self.epochs_per_stage:
                    row = self.run_epoch()
                    self._write_metrics(row)
                    self._average_actor()
                    self._export_policies()
                    self.save_checkpoint()
                    last_row = row
                    if bar is not None:
                        bar.set_postfix_str(
                            f"stage {row['stage']} steps {row['env_steps']} "
                            f"{row['env_steps_per_s']:.0f} env/s {row['grad_steps_per_s']:.0f} grad/s "
                            f"task {row['eval_task_success']:.2f} safe {row['eval_safety_success']:.2f} "
                            f"overall {row['eval_overall_success']:.2f} ({row['regulator_source']})")
                        bar.update(1)
                if self.stage_index + 1 < len(self.method.stages):
                    export_policy(self.agent, self.metadata,
                                  self.run_dir / f"stage{self.stage_index + 1}_policy.pt",
                                  self.average.mean())
                    self.stage_index += 1
                    self.epoch_in_stage = 0
                    self.workers.close()
                else:
                    break
        finally:
            if bar is not None:
                bar.close()
            self.writer.close()
        self.workers.close()
        return last_row
