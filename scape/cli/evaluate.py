"""``scape-eval``: evaluate an exported policy (``policy.pt``) on its environment.

    scape-eval --policy RUN/policy.pt [--env TASK] --episodes 100 [--seed 0]
               [--video FILE.gif [--video-episodes N]] [--json FILE]

Prints the task, safety and overall success rates with Wilson 95 % intervals. ``--video`` records the
first N episodes (default 1) from ``env.render()`` into one GIF, at the env's ``render_fps``; any
registered env made with ``render_mode="rgb_array"`` works (``scape.video``). Task and overall
success are per episode; safety success is the fraction of safe steps (its interval treats steps as
independent, so it is narrower than the truth). ``--json FILE`` also writes the result in
machine-readable form (``scape.run_dir``: what ``scape-report`` and ``scape-sweep`` read; a policy
inside a run directory records the run's env steps with it).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scape.cli import arguments
from scape.cli.signals import command, write_atomic


TRACED_EPISODES = 20   # episodes whose per-step k / k_max and contact --json keeps


class EvalError(Exception):
    pass


def evaluate(policy_path: str, env_name: str | None, episodes: int, seed: int = 0, video: str | None = None,
             video_episodes: int = 1, env_options: list[str] | None = None) -> dict:
    """Success rates of the policy over ``episodes`` episodes on ``env_name`` (None: the env it was
    trained on, from its metadata) with the env options it was trained with, updated by
    ``env_options`` (KEY=VALUE items); with ``video`` the first
    ``video_episodes`` of them are rendered into that file (``result["video"]``: path, frames)."""
    import torch

    from scape.input_files import InputFileError, read_policy
    from scape.learner.rollout import evaluation_summary, run_episode
    from scape.learner.trainer import _episode_length
    from scape.tasks import UnknownTaskError, get_task
    from scape.video import FrameRecorder, VideoError, render_fps, write_video

    path = Path(policy_path)
    try:
        policy, meta = read_policy(path, env_name)
    except InputFileError as error:
        raise EvalError(str(error)) from None
    if env_name is None:
        env_name = str(meta.get("env"))
    try:
        spec = get_task(env_name)
    except UnknownTaskError as error:
        raise EvalError(str(error)) from None
    if meta.get("env") != spec.name or meta.get("env_id") != spec.gym_id:
        raise EvalError(f"{path} is a policy for env '{meta.get('env')}', not '{env_name}'")
    from scape.tasks.env_options import EnvOptionError, parse_env_kwargs

    control = meta.get("control", "stiffness")
    try:
        options = {**dict(meta.get("env_kwargs") or {}), **parse_env_kwargs(spec, env_options or [])}
    except EnvOptionError as error:
        raise EvalError(str(error)) from None
    env_kwargs = dict(options) if video is None else {**options, "render_mode": "rgb_array"}
    try:
        env = spec.make(control, True, **env_kwargs)
    except (ImportError, ModuleNotFoundError) as error:
        raise EvalError(f"env '{env_name}' is not available ({error})") from None
    except (ValueError, TypeError) as error:   # an env option out of its range
        raise EvalError(f"--env-kwargs: {error}") from None
    recorder = None
    if video is not None:
        try:
            recorder = FrameRecorder(env)
        except VideoError as error:
            env.close()
            raise EvalError(f"no video: {error}") from None
    obs_dim = env.observation_space["observation"].shape[-1]
    goal_dim = env.observation_space["desired_goal"].shape[-1]
    if obs_dim != meta.get("obs_dim") or env.action_space.shape[-1] != meta.get("action_dim") \
            or goal_dim != meta.get("goal_dim", goal_dim):
        env.close()
        raise EvalError(f"{path} expects obs/goal/action dims {meta.get('obs_dim')}/"
                        f"{meta.get('goal_dim')}/{meta.get('action_dim')}, the env has {obs_dim}/"
                        f"{goal_dim}/{env.action_space.shape[-1]}")
    T = _episode_length(env, spec.name)

    def act(o, g):
        with torch.no_grad():
            return policy(torch.from_numpy(o), torch.from_numpy(g)).numpy()

    rows = []
    video_info = None
    try:
        for i in range(episodes):
            if recorder is not None:
                recorder.recording = i < video_episodes
            rows.append(run_episode(recorder or env, act, T, seed + i,
                                    trace=i < TRACED_EPISODES)[1])
            if recorder is not None and i + 1 == min(video_episodes, episodes):
                written = write_video(video, recorder.frames, render_fps(env))
                video_info = {"path": str(written), "frames": len(recorder.frames),
                              "episodes": min(video_episodes, episodes)}
                recorder.frames = []
    except VideoError as error:
        raise EvalError(f"--video: {error}") from None
    finally:
        env.close()
    return {**evaluation_summary(rows, T), "seed": seed, "meta": meta, "video": video_info}


@command("scape-eval")
def main(argv: list[str] | None = None) -> int:
    p = arguments.Parser(prog="scape-eval", description="Evaluate a SCAPE policy.")
    p.add_argument("--policy", required=True, type=arguments.input_file, help="RUN/policy.pt")
    p.add_argument("--env", default=None,
                   help="task (default: the one the policy was trained on, from its metadata)")
    p.add_argument("--episodes", type=arguments.count(1), default=100)
    p.add_argument("--seed", type=arguments.seed, default=10_000, help="seed of the first episode")
    p.add_argument("--threads", type=arguments.threads, default=1, help="torch threads (default 1)")
    p.add_argument("--video", type=video_file, default=None, metavar="FILE",
                   help="record the first --video-episodes episodes from env.render() into FILE (.gif)")
    p.add_argument("--video-episodes", type=arguments.count(1), default=None, metavar="N",
                   help="episodes in the video (default 1; at most --episodes)")
    p.add_argument("--env-kwargs", nargs="+", type=arguments.key_value, default=None,
                   metavar="KEY=VALUE",
                   help="env options over the ones the policy was trained with (from its "
                        "metadata), e.g. fragility_threshold=200")
    p.add_argument("--json", type=arguments.output_file, default=None, metavar="FILE",
                   help="also write the result as JSON to FILE (e.g. RUN/eval.json)")
    p.add_argument("--force", action="store_true", help="replace an existing --json or --video file")
    args = p.parse_args(argv)
    from scape.cli.train import passive_openmp
    passive_openmp()
    try:
        _check_outputs(args)
    except arguments.UsageError as error:
        return arguments.fail("scape-eval", error)
    try:
        if args.video is not None and args.video_episodes > args.episodes:
            raise EvalError(f"--video-episodes = {args.video_episodes} is more than --episodes = "
                            f"{args.episodes}")
        _check_policy(args.policy, args.env)
        env_steps = _run_env_steps(Path(args.policy).parent) if args.json is not None else None
        import torch
        torch.set_num_threads(args.threads)
        res = evaluate(args.policy, args.env, args.episodes, args.seed, video=args.video,
                       video_episodes=args.video_episodes, env_options=args.env_kwargs)
    except EvalError as error:
        print(f"scape-eval: error: {error}", file=sys.stderr)
        return 2
    meta = res["meta"]
    print(f"policy {args.policy}: method {meta.get('method')}, control {meta.get('control')}, "
          f"env {meta.get('env_id')}; {res['episodes']} episodes")
    for name in ("task", "safety", "overall"):
        rate, (lo, hi) = res[name]
        print(f"  {name:8s} success {rate:6.3f}   95% CI [{lo:.3f}, {hi:.3f}]")
    rate, (lo, hi) = res["broken"]
    print(f"  object broken in {rate:6.3f} of the episodes   95% CI [{lo:.3f}, {hi:.3f}]")
    print(f"  mean ground-truth force {res['mean_force_true']:.4g}, mean k {res['mean_k']:.3g}")
    print(f"  k / k_max in free motion {res['k_free']:.3g}, in contact {res['k_contact']:.3g} "
          f"({res['contact_share']:.0%} of the steps in contact)")
    if res["video"]:
        v = res["video"]
        print(f"  video {v['path']}: {v['episodes']} episode(s), {v['frames']} frames")
    if args.json is not None:
        _write_json(Path(args.json), res, env_steps)
    return 0


def video_file(text: str) -> Path:
    """--video: a known video format, in a folder this command can write."""
    from scape.video import VideoError, check_video_path

    try:
        check_video_path(text)
    except VideoError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return arguments.output_file(text)


video_file.bad = ["eval.avi", "eval", ".", "/nonexistent/eval.gif", "/proc/x/eval.gif"]  # type: ignore[attr-defined]


def _check_outputs(args: argparse.Namespace) -> None:
    """What scape-eval writes, before any episode: --video-episodes only with --video, at most
    --episodes; seeds in range; no file replaced without --force."""
    if args.video_episodes is not None and args.video is None:
        raise arguments.UsageError("--video-episodes applies only with --video")
    args.video_episodes = 1 if args.video_episodes is None else args.video_episodes
    arguments.check_seeds("--seed", args.seed, args.episodes)
    for option, path in (("--json", args.json), ("--video", args.video)):
        arguments.refuse_existing(option, path, args.force)
    if args.json is not None and args.video is not None and args.json.resolve() == args.video.resolve():
        raise arguments.UsageError("--json and --video name the same file")


def _check_policy(path: str, env: str | None) -> None:
    """The policy file, before torch loads: a bad one costs what --help costs."""
    from scape.input_files import InputFileError, read_policy_metadata

    try:
        read_policy_metadata(path, env)
    except InputFileError as error:
        raise EvalError(str(error)) from None


def _run_env_steps(run: Path) -> int | None:
    """The env steps of the run a policy lies in (its metrics.csv), for --json; None outside a
    run. Read before any episode: a damaged metrics.csv is refused then."""
    from scape.run_dir import RunDirError, read_metrics

    try:
        rows = read_metrics(run)
    except RunDirError as error:
        raise EvalError(f"{error} (read for --json: the run's env steps)") from None
    return int(rows[-1]["env_steps"]) if rows else None


def _write_json(path: Path, res: dict, env_steps: int | None) -> None:
    """The result as JSON, written atomically, with the env steps of the run the policy is in."""
    import json

    from scape.run_dir import eval_to_json

    write_atomic(path, json.dumps(eval_to_json(res, env_steps), indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
