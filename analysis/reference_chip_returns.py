"""What the authors' Chip demonstrations are worth on the authors' own MuJoCo model, against
staying where the episode started: the reference for analysis/demo_returns.py --env chip.

    python analysis/reference_chip_returns.py --xml ASSETS/Chip_scape.xml [--episodes 25] [--seed 0]
                                              [--stiffness K] [--velocity-units per-step|per-second]

The model is not part of this project: ``--xml`` is ``Chip_scape.xml`` of a checkout of the
authors' repository, mk37972/SCAPE, in ASSETS = ``modified_gym/envs/robotics/assets/scape/``.
MuJoCo 3 rejects its ``<option apirate="200">`` (an attribute of the old remote API, no part of the
simulation), so the script reads the file's text, deletes that one attribute and compiles the
rest unchanged: the files it includes are read from the XML's folder and meshes and textures are
found through its ``meshdir`` and ``texturedir`` from that folder, as a load from the file
would. The compiled model is the one of a copy of the file without that attribute (byte for byte,
``mj_saveModel``). The checkout itself is only read.

The rules are those of the authors' code, stepped directly on the model: ChipEnv of
``modified_gym/envs/robotics/{fetch_env.py,robot_env.py,utils.py}`` (20 substeps of 2 ms, 50
steps, uncertainties off, ``pert_type='none'``) and the script of ``demo_generation_Chip.py``.
The wrist is in position control (k = k_max = 50, ``n_actions = 3``) or, with ``--stiffness K``,
held at k = K k_max. The achieved goal's velocity part is the authors' 5 grip_velp with
grip_velp = xvelp dt, a displacement per step (``--velocity-units per-step``); ``per-second``
takes 5 xvelp instead, the other reading of the paper, for comparison.

Per episode (reset(seed), reset(seed + 1), ...): its return under the paper's reward
-[d >= 0.05] - 0.02 |F| (d the distance of the achieved goal, position and velocity part, to
the goal, F the authors' filtered wrist force), the first step with d < 0.05 (-1 if none), the
safety part of the return (what the force term took), the return of an episode that keeps the
chip where it started (its initial achieved goal held for all T steps, no force), whether the chip
ends within 0.05 of the goal position, and the peak filtered touch force on the chip. Summary: the
mean return, how many beat staying away, the success count and the median peak touch force.
"""
from __future__ import annotations

import argparse
import os
import re
import sys

import mujoco
import numpy as np

N_SUBSTEPS = 20   # ChipEnv: n_substeps=20
HORIZON = 50      # max_episode_steps=50
K_MAX = 50.0      # k_lim
THRESHOLD = 0.05  # distance_threshold
FORCE_WEIGHT = 0.02
GOAL_BASE = np.array([1.015, 0.78, -0.09])

_APIRATE = re.compile(r"""\s+apirate\s*=\s*("[^"]*"|'[^']*')""")
_INCLUDE = re.compile(r"""<include\s+file\s*=\s*["']([^"']+)["']""")


class ModelError(Exception):
    """The XML cannot be read or compiled, or is not the authors' Chip model."""


def load_model(path: str) -> mujoco.MjModel:
    """The authors' model of ``path`` with its ``apirate`` attribute deleted, nothing else."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        with open(path, encoding="utf-8") as f:
            text = _APIRATE.sub("", f.read())
        include: dict[str, bytes] = {}
        pending = _INCLUDE.findall(text)
        while pending:
            name = pending.pop()
            if name in include:
                continue
            with open(os.path.join(folder, name), "rb") as f:
                include[name] = f.read()
            pending += _INCLUDE.findall(include[name].decode("utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise ModelError(f"cannot read {path}: {error}") from None
    try:
        spec = mujoco.MjSpec.from_string(text, include=include)
        spec.modelfiledir = folder
        return spec.compile()
    except ValueError as error:
        raise ModelError(f"cannot compile {path}: {' '.join(str(error).split())}") from None


class ReferenceChip:
    """ChipEnv of the authors' code on ``model``, the wrist's stiffness held at ``k``."""

    def __init__(self, model: mujoco.MjModel, k: float, per_second: bool) -> None:
        m = self.m = model
        self.d = mujoco.MjData(m)
        self.k = k
        self.per_second = per_second
        self.dt = m.opt.timestep * N_SUBSTEPS  # 0.04

        def name_id(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise ModelError(f"the model has no {kind.name[6:].lower()} {name!r}: "
                                 "not the authors' Chip_scape.xml")
            return i

        self.grip = name_id(mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
        self.chip = name_id(mujoco.mjtObj.mjOBJ_BODY, "object0")
        self.chip_qpos = m.jnt_qposadr[name_id(mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")]
        self.wrist_q = m.sensor_adr[name_id(mujoco.mjtObj.mjOBJ_SENSOR, "robot0:Sjp_WRJ0")]
        self.touch = m.sensor_adr[name_id(mujoco.mjtObj.mjOBJ_SENSOR, "object_frc")]
        if m.nu < 3:
            raise ModelError("the model has fewer than 3 actuators: not the authors' Chip_scape.xml")
        self.kp = m.actuator_gainprm[2, 0]                 # 50
        self.lo, self.hi = m.actuator_ctrlrange[2]         # -1, 1
        self.wrist_stiffness = m.jnt_stiffness[name_id(mujoco.mjtObj.mjOBJ_JOINT, "robot0:WRJ0")]
        self.F = self.touch_F = 0.0
        self.goal = GOAL_BASE.copy()

        # _env_setup: initial_qpos all 0, forward, 10 sim.step() (each 20 mj_step), ctrl = 0
        d = self.d
        mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)
        for _ in range(10 * N_SUBSTEPS):
            mujoco.mj_step(m, d)
        self.initial = (d.time, d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy())

    def reset(self, rng: np.random.Generator) -> dict:
        # sim.set_state(initial_state) (time, qpos, qvel); the warmstart is restored too, so that
        # an episode does not depend on the ones before it (mujoco_py would carry it over)
        m, d = self.m, self.d
        d.time, d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = self.initial
        self.F = self.touch_F = 0.0
        d.qpos[self.chip_qpos] += rng.random() * 0.5 - 0.25  # chip x += U(-0.25, 0.25)
        mujoco.mj_forward(m, d)
        d.ctrl[:] = 0.0
        offset = np.array([0.45 * rng.random() - 0.24, 0.30 * rng.random(), 0.0])
        offset[2] = offset[1]
        self.goal = GOAL_BASE + offset
        return self.observe()

    def observe(self) -> dict:
        m, d = self.m, self.d
        grip = d.site_xpos[self.grip].copy()
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, self.grip)  # mujoco_py get_site_xvelp
        velocity = jacp @ d.qvel
        chip = d.xpos[self.chip].copy()
        q0 = d.sensordata[self.wrist_q]
        raw = (d.ctrl[2] - q0) * self.kp - q0 * self.wrist_stiffness
        self.F = self.F + (raw - self.F) * self.dt / 0.05  # the authors' filter, alpha = 0.8
        self.touch_F = self.touch_F + (d.sensordata[self.touch] - self.touch_F) * self.dt / 0.1
        velocity_term = 5.0 * velocity if self.per_second else 5.0 * velocity * self.dt
        return dict(o_rel=chip - grip, g_rel=self.goal - chip,
                    ag=np.concatenate([chip, velocity_term]),
                    g=np.concatenate([self.goal, np.zeros(3)]),
                    F=self.F, touch_F=self.touch_F, chip=chip)

    def step(self, action: list[float]) -> dict:
        m, d = self.m, self.d
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        d.ctrl[0] += 0.05 * a[0]  # accumulated, never clipped by the env
        d.ctrl[1] += 0.05 * a[1]
        q0 = d.sensordata[self.wrist_q]  # utils.ctrl_set_action reads the joint position sensor
        posdiff = np.clip(q0 + a[2], self.lo, self.hi) - q0
        desired = posdiff * self.k + q0 * self.wrist_stiffness
        current = (d.ctrl[2] - q0) * self.kp
        d.ctrl[2] = d.ctrl[2] + (desired - current) / self.kp  # = q0 + (k / 50) posdiff
        for _ in range(N_SUBSTEPS):
            mujoco.mj_step(m, d)
        return self.observe()


def run_episode(env: ReferenceChip, seed: int) -> dict:
    """One episode of the authors' demonstration script from reset(seed)."""
    obs = env.reset(np.random.default_rng(seed))
    stay = HORIZON * -float(np.linalg.norm(obs["ag"] - obs["g"]) >= THRESHOLD)
    record: list[tuple[float, float, float, float]] = []

    def step(action: list[float]) -> dict:
        ob = env.step(action)
        record.append((float(np.linalg.norm(ob["ag"] - ob["g"])), ob["F"], ob["touch_F"],
                       float(np.linalg.norm(ob["chip"] - env.goal))))
        return ob

    t = 0
    o_rel = obs["o_rel"]
    test = o_rel + np.array([0, 0, 0.03])  # the authors' first test: o_rel + 3 cm in z
    # phase 1, to the chip (as the authors' loop: the test is on the o_rel of the action before)
    while np.linalg.norm(test) >= 0.02 and t < HORIZON:
        test = o_rel.copy()
        obs = step([-(test[1] + test[2]) * 3, test[0] * 3, 0.05])
        t += 1
        o_rel = obs["o_rel"]
    # phase 2, push to the goal
    while np.linalg.norm(obs["g_rel"]) >= 0.01 and t < HORIZON:
        g_rel = obs["g_rel"]
        obs = step([-(g_rel[1] + g_rel[2]) * 3, g_rel[0] * 3, 1.0])
        t += 1
    # phase 3, hold
    while t < HORIZON:
        obs = step([0.0, 0.0, 1.0])
        t += 1
    distance, F, touch_F, goal_distance = np.array(record).T
    miss = (distance >= THRESHOLD).astype(float)
    safety = -FORCE_WEIGHT * np.abs(F)
    hits = np.flatnonzero(distance < THRESHOLD)
    return dict(ret=float((-miss + safety).sum()), safety=float(safety.sum()), stay=stay,
                first=int(hits[0]) if hits.size else -1, success=bool(goal_distance[-1] < THRESHOLD),
                peak_touch=float(touch_F.max()))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xml", required=True, metavar="PATH",
                        help="Chip_scape.xml of a checkout of mk37972/SCAPE "
                             "(modified_gym/envs/robotics/assets/scape/)")
    parser.add_argument("--episodes", type=int, default=25)
    parser.add_argument("--seed", type=int, default=0, help="first episode seed (default 0)")
    parser.add_argument("--stiffness", type=float, default=None, metavar="K",
                        help="wrist held at k = K k_max (0 < K <= 1; default position control, k = k_max)")
    parser.add_argument("--velocity-units", choices=("per-step", "per-second"), default="per-step",
                        help="velocity part of the achieved goal: 5 xvelp dt (the authors' code, "
                             "default) or 5 xvelp")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.stiffness is not None and not 0 < args.stiffness <= 1:
        parser.error("--stiffness must be in (0, 1]")

    k = K_MAX if args.stiffness is None else args.stiffness * K_MAX
    try:
        env = ReferenceChip(load_model(args.xml), k, args.velocity_units == "per-second")
    except ModelError as error:
        print(f"reference_chip_returns: error: {error}", file=sys.stderr)
        return 2

    control = ("position control (k = k_max)" if args.stiffness is None
               else f"k held at {args.stiffness:g} k_max")
    print(f"{args.episodes} episodes of the authors' Chip script on {args.xml} (mujoco "
          f"{mujoco.__version__}), {control}, velocity {args.velocity_units}")
    print(f"{'episode':>7} {'return':>8} {'first d<0.05':>13} {'safety part':>12} {'stay away':>10}"
          f" {'success':>8} {'peak touch N':>13}")
    results = []
    for seed in range(args.seed, args.seed + args.episodes):
        r = run_episode(env, seed)
        results.append(r)
        print(f"{seed:>7} {r['ret']:>8.2f} {r['first']:>13} {r['safety']:>12.2f} {r['stay']:>10.0f}"
              f" {int(r['success']):>8} {r['peak_touch']:>13.1f}")
    returns = np.array([r["ret"] for r in results])
    beats = sum(r["ret"] > r["stay"] for r in results)
    print(f"mean return {returns.mean():.2f} (min {returns.min():.2f}, max {returns.max():.2f}); "
          f"{beats} of {len(results)} beat staying away")
    print(f"success {sum(r['success'] for r in results)} of {len(results)}; median peak touch force "
          f"{np.median([r['peak_touch'] for r in results]):.0f} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
