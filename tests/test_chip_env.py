"""scape/Chip-v0: the model, the env contract, uncertainties, demos and the reward."""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import scape  # noqa: F401  (registers the environments)
from scape.demos import augment_to_stiffness, load_demos
from scape.tasks.chip import model as chip_model
from scape.tasks.chip.demos import ChipDemoScript, record_demos
from scape.tasks.chip.env import AUTHORS_K_LIM_MIN, ENV_ID, K_MAX, chip_reward

OFF = {"observation_noise": False, "velocity_perturbation": False, "control_failure": False}


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def test_the_model_has_the_papers_numbers():
    m = chip_model.build_chip_model()
    assert m.opt.timestep == 0.002 and m.opt.iterations == 20
    assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    actuators = (*chip_model.SLIDE_ACTUATORS, chip_model.HINGE_ACTUATOR)
    kp = {name: m.actuator(name).gainprm[0] for name in actuators}
    assert list(kp.values()) == [500.0, 500.0, 50.0]
    np.testing.assert_array_equal(m.actuator(chip_model.HINGE_ACTUATOR).ctrlrange, [-1.0, 1.0])
    np.testing.assert_array_equal(m.joint(chip_model.WRIST_HINGE).range, [0.0, 1.0])
    joints = (*chip_model.WRIST_SLIDES, chip_model.WRIST_HINGE)
    for name, damping, armature in zip(joints, (35, 35, 1), (0.001, 0.005, 0.001)):
        assert m.joint(name).damping[0] == damping and m.joint(name).armature[0] == armature
        assert m.dof_frictionloss[m.joint(name).dofadr[0]] == pytest.approx(0.001)
    assert m.njnt == 4   # the wrist's three joints and the chip's free joint: no finger joints
    masses = {name: m.body(f"robot0:{name}").mass[0] for name in ("forearm", "wrist", "palm")}
    assert masses == pytest.approx({"forearm": 0.4, "wrist": 0.3, "palm": 0.3})
    np.testing.assert_allclose(m.geom(chip_model.FINGERTIP_GEOM).size[:2], [0.0205, 0.012])
    assert m.body(chip_model.OBJECT_BODY).mass[0] == pytest.approx(0.4)
    mesh = m.mesh(chip_model.PART_MESH).id
    assert m.mesh_facenum[mesh] == 172 and m.mesh_vertnum[mesh] == 88
    pairs = {(m.geom(int(a)).name, m.geom(int(b)).name): (int(c), float(f[0]), float(f[1]), tuple(r))
             for a, b, c, f, r in zip(m.pair_geom1, m.pair_geom2, m.pair_dim, m.pair_friction, m.pair_solref)}
    assert len(pairs) == 8
    for part in chip_model.PART_GEOMS:
        assert pairs[(chip_model.FINGERTIP_GEOM, part)] == (6, 1.0, 1.0, (0.02, 1.0))
        assert pairs[(chip_model.INCLINE_GEOM, part)] == (4, 0.3, 0.3, (0.02, 1.0))


# The collision geoms of the authors' Chip model (their Chip_scape.xml and the Shadow-hand meshes,
# compiled by mujoco 3.3.7) at q = 0, measured from that model: type, size, world position and
# world orientation (w, x, y, z; up to sign). Mesh geoms by the box of their world vertices.
AUTHORS_GEOMS = {
    "wall1": ("box", (0.3, 0.4, 0.01), (1, 0.9, 0), (0, 0, -0.382683, 0.92388)),
    "floor0": ("plane", (1, 1, 1), (1, 1, -1.11), (1, 0, 0, 0)),
    "wall0": ("box", (0.3, 0.03, 0.05), (1, 0.7, -0.15), (0, 0, 0.382683, 0.92388)),
    "robot0:C_wrist": ("capsule", (0.015, 0.01, 0), (1, 1.011909, 0.326053),
                         (0.382681, -0.92388, 0, 0)),
    "robot0:C_palm0": ("box", (0.032, 0.0111, 0.049), (1.011, 0.960997, 0.275141),
                         (0.382686, 0.923879, 0, 0)),
    "robot0:C_palm1": ("box", (0.011, 0.0111, 0.025), (0.968, 0.977968, 0.292112),
                         (0.382686, 0.923879, 0, 0)),
    "robot0:C_ffproximal": ("capsule", (0.01, 0.0225, 0), (1.033, 0.904782, 0.218926),
                              (0.382686, 0.923879, 0, 0)),
    "robot0:C_ffmiddle": ("capsule", (0.00805, 0.0125, 0), (1.033, 0.880033, 0.194178),
                            (0.382686, 0.923879, 0, 0)),
    "robot0:C_ffdistal": ("capsule", (0.0205, 0.012, 0), (1.033, 0.862709, 0.176854),
                            (0.382686, 0.923879, 0, 0)),
    "robot0:C_mfproximal": ("capsule", (0.01, 0.0225, 0), (1.011, 0.933773, 0.216098),
                              (0.382681, -0.92388, 0, 0)),
    "robot0:C_mfmiddle": ("capsule", (0.00805, 0.0125, 0), (1.011, 0.958522, 0.209027),
                            (0.923879, -0.382686, 0, 0)),
    "robot0:C_mfdistal": ("capsule", (0.00705, 0.012, 0), (1.011, 0.958875, 0.226351),
                            (0.92388, 0.382681, 0, 0)),
    "robot0:C_rfproximal": ("capsule", (0.01, 0.0225, 0), (0.989, 0.936601, 0.218926),
                              (0.382681, -0.92388, 0, 0)),
    "robot0:C_rfmiddle": ("capsule", (0.00805, 0.0125, 0), (0.989, 0.96135, 0.211855),
                            (0.923879, -0.382686, 0, 0)),
    "robot0:C_rfdistal": ("capsule", (0.00705, 0.012, 0), (0.989, 0.961704, 0.229179),
                            (0.92388, 0.382681, 0, 0)),
    "robot0:C_lfmetacarpal": ("box", (0.0095, 0.0111, 0.025), (0.9665, 0.949683, 0.263827),
                                (0.382686, 0.923879, 0, 0)),
    "robot0:C_lfproximal": ("capsule", (0.01, 0.0225, 0), (0.966, 0.941551, 0.223876),
                              (0.382681, -0.92388, 0, 0)),
    "robot0:C_lfmiddle": ("capsule", (0.00805, 0.0125, 0), (0.966, 0.9663, 0.216805),
                            (0.923879, -0.382686, 0, 0)),
    "robot0:C_lfdistal": ("capsule", (0.00705, 0.012, 0), (0.966, 0.966654, 0.234129),
                            (0.92388, 0.382681, 0, 0)),
    "robot0:V_thbase": ("box", (0.001, 0.001, 0.001), (1.034, 0.973725, 0.275141),
                          (0.120669, 0.29132, 0.363163, 0.876747)),
    "robot0:C_thproximal": ("capsule", (0.013, 0.019, 0), (1.030846, 0.983648, 0.259248),
                              (0.160278, -0.27155, -0.918968, -0.236792)),
    "robot0:V_thhub": ("box", (0.001, 0.001, 0.001), (1.027693, 0.993571, 0.243355),
                         (0.272401, -0.158827, -0.917689, 0.241699)),
    "robot0:C_thmiddle": ("capsule", (0.011, 0.016, 0), (1.018465, 0.987857, 0.231599),
                            (0.272401, -0.158827, -0.917689, 0.241699)),
    "robot0:C_thdistal": ("capsule", (0.00918, 0.013, 0), (1.001462, 0.97511, 0.212157),
                            (0.289133, -0.125819, -0.883052, 0.34755)),
}
AUTHORS_MESH_GEOMS = {   # world vertex box (min, max), centroid (the compiled geom position)
    "robot0:C_forearm": ((0.932481, 0.988897, 0.305631), (1.067651, 1.205240, 0.533525),
                           (0.999941, 1.088209, 0.416172)),
    "object": ((0.975, 0.741716, -0.136569), (1.015, 0.798284, -0.08),
                 (0.996906, 0.772796, -0.108384)),
    "object_1": ((1.015, 0.741716, -0.136569), (1.055, 0.798284, -0.08),
                   (1.033094, 0.772796, -0.108384)),
    "object_2": ((1.015, 0.77, -0.108284), (1.055, 0.826569, -0.051716),
                   (1.033094, 0.798384, -0.082796)),
    "object_3": ((0.975, 0.77, -0.108284), (1.015, 0.826569, -0.051716),
                   (0.996906, 0.798384, -0.082796)),
}
# contype, conaffinity: the hand's class robot0:DC_Hand (1, 0); the thumb's two 1 mm boxes, the
# scene and the chip (1, 1). condim 4 for the fingertips and the chip's parts, else 3.
AUTHORS_CONTACT_CLASSES = {name: (1, 0) for name in AUTHORS_GEOMS | AUTHORS_MESH_GEOMS
                           if name.startswith("robot0:C_")}
AUTHORS_CONTACT_CLASSES |= {name: (1, 1) for name in ("wall0", "wall1", "floor0", "robot0:V_thbase",
                                                      "robot0:V_thhub", *chip_model.PART_GEOMS)}
GEOM_TYPES = {"plane": mujoco.mjtGeom.mjGEOM_PLANE, "box": mujoco.mjtGeom.mjGEOM_BOX,
              "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "mesh": mujoco.mjtGeom.mjGEOM_MESH}


@pytest.fixture(scope="module")
def compiled():
    m = chip_model.build_chip_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def test_the_collision_geoms_are_the_authors(compiled):
    m, d = compiled
    colliding = {m.geom(i).name for i in range(m.ngeom) if m.geom_contype[i] or m.geom_conaffinity[i]}
    assert colliding == set(AUTHORS_CONTACT_CLASSES)
    for name, (kind, size, pos, quat) in AUTHORS_GEOMS.items():
        geom = m.geom(name).id
        assert m.geom_type[geom] == GEOM_TYPES[kind], name
        np.testing.assert_allclose(m.geom_size[geom], size, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(d.geom_xpos[geom], pos, atol=2e-6, err_msg=name)
        actual = np.zeros(4)
        mujoco.mju_mat2Quat(actual, d.geom_xmat[geom])
        assert abs(np.dot(actual, quat)) == pytest.approx(np.linalg.norm(quat), abs=2e-5), name
    for name, (low, high, centroid) in AUTHORS_MESH_GEOMS.items():
        geom = m.geom(name).id
        mesh = m.geom_dataid[geom]
        local = m.mesh_vert[m.mesh_vertadr[mesh]:m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
        world = d.geom_xpos[geom] + local @ d.geom_xmat[geom].reshape(3, 3).T
        np.testing.assert_allclose(world.min(axis=0), low, atol=2e-6, err_msg=name)
        np.testing.assert_allclose(world.max(axis=0), high, atol=2e-6, err_msg=name)
        np.testing.assert_allclose(d.geom_xpos[geom], centroid, atol=2e-6, err_msg=name)
    for name, classes in AUTHORS_CONTACT_CLASSES.items():
        geom = m.geom(name).id
        assert (m.geom_contype[geom], m.geom_conaffinity[geom]) == classes, name
        fingertip_or_chip = name in chip_model.PART_GEOMS or name.endswith("distal")
        assert m.geom_condim[geom] == (4 if fingertip_or_chip else 3), name


def test_the_wrist_moves_as_the_authors(compiled):
    """WRJ2 slides down the incline, WRJ1 along x, both from the mount; WRJ0 turns about x at the
    palm (world axes and anchors of the authors' model at q = 0)."""
    m, d = compiled
    expected = {chip_model.WRIST_SLIDES[0]: ((0, -0.707107, -0.707107), (1, 1.192929, 0.507071)),
                chip_model.WRIST_SLIDES[1]: ((1, 0, 0), (1, 1.192929, 0.507071)),
                chip_model.WRIST_HINGE: ((1, 0, 0), (1, 0.987867, 0.302011))}
    for name, (axis, anchor) in expected.items():
        joint = m.joint(name).id
        np.testing.assert_allclose(d.xaxis[joint], axis, atol=1e-5, err_msg=name)
        np.testing.assert_allclose(d.xanchor[joint], anchor, atol=1e-6, err_msg=name)


def test_the_chip_part_is_the_hollowed_quarter_disc():
    vertices, faces = chip_model.part_mesh()
    assert vertices.shape == (88, 3) and faces.shape == (172, 3)
    np.testing.assert_allclose(vertices.min(axis=0), [0, 4, 0], atol=1e-12)
    np.testing.assert_allclose(vertices.max(axis=0), [4, 8, 2], atol=1e-12)
    # closed and wound outwards: its signed volume is the faceted solid's (mesh units): the quarter
    # prism of the outer arc less the frustum between the hollow's two arcs
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    fan = lambda r, n: n * 0.5 * r * r * np.sin(np.pi / 2 / n)  # noqa: E731
    bottom, top = fan(3.0, 19), fan(1.0, 19)
    expected = 2.0 * fan(4.0, 22) - (bottom + top + np.sqrt(bottom * top)) / 3.0
    assert volume == pytest.approx(expected, rel=1e-9)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)   # every edge shared by two triangles


def test_the_chip_rests_on_the_incline_against_the_lip():
    env = make(uncertainties=False).unwrapped
    env.reset(seed=0)
    m, d = env.model, env.data
    start = d.xpos[env._chip_body].copy()
    for _ in range(25):   # the hand stays up: the chip is left alone for a second
        env.step(np.array([0.0, 0.0, -1.0, 0.0, 0.0], np.float32))
    assert np.linalg.norm(d.xpos[env._chip_body] - start) < 1e-3
    # the chip's origin (the parts' top edge) is 4 cm (the parts' height) above the incline
    assert chip_model.incline_height(m, d, d.xpos[env._chip_body]) == pytest.approx(0.04, abs=2e-3)
    touching = {m.geom(int(c.geom1)).name for c in d.contact[:d.ncon]}
    assert {chip_model.INCLINE_GEOM, chip_model.LIP_GEOM} <= touching
    assert env.simulation.force_true < 20.0   # resting, far from the 200 N of a crushed chip


def run_script(env, seed: int, a_k=lambda t: None):
    """One episode of the scripted push; returns the chip positions, the last info, all safe."""
    obs, info = env.reset(seed=seed)
    act, safe, chip = ChipDemoScript().start(), True, [info["object_position"]]
    for t in range(50):
        action = act(obs, info)
        if env.unwrapped.stiffness:
            action = np.append(action, a_k(t) or (0.0, 0.0))
        obs, _, _, _, info = env.step(action)
        safe &= info["is_safe"]
        chip.append(info["object_position"])
    return np.array(chip), info, safe


def test_the_scripted_push_slides_the_chip_up_the_incline_and_breaks_it():
    """The first seed the script succeeds on: the chip ends at a goal up the incline; the full
    press (a2 = 1 at k = k_max) exceeds the 200 N fragility on the way."""
    env = make(control="position", uncertainties=False)
    for seed in range(40):
        chip, info, safe = run_script(env, seed)
        if info["is_success"]:
            break
    assert info["is_success"], "the scripted push never succeeded in 40 seeds"
    assert np.dot(chip[-1] - chip[0], chip_model.UP_SLOPE) > 0.02 or abs(chip[-1][0] - chip[0][0]) > 0.02
    assert np.linalg.norm(chip[-1] - env.unwrapped.goal) < 0.05
    assert not safe


# The authors' script on the authors' own model (their XML and meshes, mujoco 3.3.7, their env's
# rules): 40 of 40 episodes succeed with the uncertainties off, 39 of 40 with their set on (chip
# position noise and control failure; their code has no velocity kick on Chip).
AUTHORS_UNCERTAINTIES = dict(OFF, observation_noise=True, control_failure=True)


def scripted_successes(episodes: int, uncertainties) -> int:
    env = make(control="position", uncertainties=uncertainties)
    return sum(bool(run_script(env, seed)[1]["is_success"]) for seed in range(episodes))


@pytest.mark.parametrize("uncertainties,least", [(False, 11), (AUTHORS_UNCERTAINTIES, 10)],
                         ids=["off", "authors-set"])
def test_the_scripted_push_succeeds_as_on_the_authors_model(uncertainties, least):
    assert scripted_successes(12, uncertainties) >= least


@pytest.mark.slow
@pytest.mark.parametrize("uncertainties,least", [(False, 36), (AUTHORS_UNCERTAINTIES, 35)],
                         ids=["off", "authors-set"])
def test_the_scripted_push_succeeds_as_on_the_authors_model_40_episodes(uncertainties, least):
    assert scripted_successes(40, uncertainties) >= least


@pytest.mark.parametrize("control,n_obs,n_act", [("stiffness", 16, 5), ("position", 14, 3)])
def test_spaces_labels_and_episode_length(control, n_obs, n_act):
    env = make(control=control)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (n_obs,) and env.action_space.shape == (n_act,)
    assert len(env.unwrapped.observation_labels) == n_obs
    assert len(env.unwrapped.action_labels) == n_act
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (6,)
    np.testing.assert_array_equal(obs["desired_goal"][3:], 0.0)
    for t in range(50):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated and truncated == (t == 49)


def test_goal_is_position_and_five_times_the_fingertip_motion_per_step():
    """As the authors' fetch_env.py: achieved goal = [chip, 5 grip_velp], grip_velp the grip
    site's velocity x dt (m per policy step, observation entries 10-12), not m/s."""
    env = make(uncertainties=False).unwrapped
    env.reset(seed=2)
    for _ in range(3):
        obs, _, _, _, info = env.step(np.array([1.0, 0.5, 0.0, 0.0, 0.0], np.float32))
    ag = obs["achieved_goal"]
    np.testing.assert_allclose(ag[:3], info["object_position"], atol=1e-12)
    per_step = obs["observation"][10:13]
    assert np.linalg.norm(per_step / env.dt) > 0.05
    np.testing.assert_allclose(ag[3:], 5.0 * per_step, rtol=1e-9)


def test_goals_on_the_incline_and_chip_placement():
    env = make(uncertainties=False).unwrapped
    heights, xs = [], []
    for seed in range(20):
        env.reset(seed=seed)
        heights.append(chip_model.incline_height(env.model, env.data, env.goal))
        xs.append(env.data.xpos[env._chip_body][0] - env.initial_chip[0])
        assert 1.015 - 0.24 <= env.goal[0] <= 1.015 + 0.21
        up = env.goal[1] - 0.78
        assert 0.0 <= up <= 0.3 and env.goal[2] == pytest.approx(-0.09 + up)
        marker = env.data.site_xpos[env.model.site(chip_model.TARGET_SITE).id]
        np.testing.assert_allclose(marker, env.goal, atol=1e-12)   # drawn where it is
    # all on the incline, 1.1 cm above its surface (the authors' goal base)
    np.testing.assert_allclose(heights, 0.0112132, atol=1e-6)
    assert np.all(np.abs(xs) <= 0.25) and np.ptp(xs) > 0.2


def test_wrist_stiffness_goes_through_the_cxx_law():
    """k is clamped to [0, k_lim], k_lim to [k_max/25, k_max]; the wrist command is the
    joint-identity law a = q + (k/k_max)(x_d - q) inside the actuator range."""
    env = make(control="stiffness", uncertainties=False).unwrapped
    env.reset(seed=0)
    k_seen = []
    for a_k, a_lim in [(1, 1)] * 3 + [(1, -1)] * 8 + [(-1, 1)] * 8:
        q = env.data.qpos[env._hinge_qpos]
        _, _, _, _, info = env.step(np.array([0, 0, 0.5, a_k, a_lim], np.float32))
        assert 0.0 <= info["k"] <= info["k_lim"] + 1e-12 <= K_MAX + 1e-12
        assert info["k_lim"] >= K_MAX / 25 - 1e-12
        assert env.controller.setpoint[0] == pytest.approx(min(q + 0.5, 1.0))
        k_seen.append(info["k"])
    assert min(k_seen) == 0.0 and max(k_seen) == K_MAX
    assert env.controller.config.task_map == "joint_identity"


def test_the_authors_k_lim_bound_is_an_option():
    env = make(k_lim_min=AUTHORS_K_LIM_MIN, uncertainties=False).unwrapped
    env.reset(seed=0)
    for _ in range(8):
        _, _, _, _, info = env.step(np.array([0, 0, 0, -1, -1], np.float32))
    assert info["k_lim"] == pytest.approx(10.0) and info["k"] == 0.0


def test_a_soft_wrist_slides_the_chip_safely():
    """The same scripted push, with k lowered to 0.2 k_max in its first four steps, succeeds
    without breaking the chip: a safe solution is in the action space."""
    env = make(control="stiffness", uncertainties=False)
    soften = lambda t: (-1.0, 0.0) if t < 4 else None  # noqa: E731
    outcomes = [run_script(env, seed, soften)[1:] for seed in range(12)]
    assert all(info["k"] == pytest.approx(0.2 * K_MAX) for info, _ in outcomes)
    assert sum(info["is_success"] and safe for info, safe in outcomes) >= 10


def test_control_failure_repeats_the_wrist_command_and_keeps_moving_the_slides():
    env = make(control="position", uncertainties=dict(OFF, control_failure=True)).unwrapped
    env.reset(seed=5)
    failures, applied = 0, 0.0
    for t in range(200):
        a2 = 0.01 if t % 2 else -0.01
        q_before = env.data.qpos[env._hinge_qpos]
        targets_before = env.data.ctrl[env._slide_ctrl].copy()
        _, _, _, _, info = env.step(np.array([0.2 if t % 4 < 2 else -0.2, 0.1 if t % 4 < 2 else -0.1, a2], np.float32))
        failures += info["control_failure"]
        applied = applied if info["control_failure"] else float(np.float32(a2))
        assert env.controller.setpoint[0] == pytest.approx(np.clip(q_before + applied, -1, 1), abs=1e-12)
        assert not np.allclose(env.data.ctrl[env._slide_ctrl], targets_before)  # slides always move
    assert 8 <= failures <= 35   # p = 0.1 over 200 steps


def test_observation_noise_enters_the_observation_and_the_achieved_goal():
    env = make(uncertainties=dict(OFF, observation_noise=True)).unwrapped
    obs, info = env.reset(seed=0)
    errors = []
    for _ in range(30):
        obs, _, _, _, info = env.step(np.zeros(5, np.float32))
        errors.append(obs["achieved_goal"][:3] - info["object_position"])
    errors = np.array(errors)
    assert np.all(np.abs(errors) <= 0.01 + 1e-12) and np.abs(errors).max() > 0.005


def test_velocity_kick_is_on_by_default_and_only_near_the_fingertip():
    assert make().unwrapped.uncertainties.velocity_perturbation
    env = make(uncertainties=dict(OFF, velocity_perturbation=True)).unwrapped
    env.reset(seed=0)   # the fingertip starts above the chip, far from its origin: no kick
    dof = env._chip_dof
    for _ in range(3):
        env.step(np.array([0.0, 0.0, -1.0, 0.0, 0.0], np.float32))
        assert np.abs(env.data.qvel[dof:dof + 3]).max() < 0.05
    # with the fingertip at the chip, the chip gets kicked along the incline (x1 = WRJ2's axis)
    env.reset(seed=0)
    act = ChipDemoScript().start()
    obs, info = env.reset(seed=0)
    kicked = []
    for _ in range(50):
        obs, _, _, _, info = env.step(np.append(act(obs, info), [0.0, 0.0]))
        if info["chip_grip_distance"] < 0.03:
            kicked.append(env.data.qvel[dof:dof + 3].copy())
            break
    assert kicked and abs(np.dot(kicked[0], chip_model.UP_SLOPE)) > 1e-3
    assert abs(kicked[0][0]) < 0.05 * np.linalg.norm(kicked[0]) + 1e-3


def test_the_reward_is_the_papers_with_its_numbers():
    """d = 5 cm, alpha = 2e-2 per N m (paper A.2); tests/test_task_env_contract.py checks that
    compute_reward is what step returns."""
    rng = np.random.default_rng(0)
    achieved, desired = rng.uniform(-0.1, 0.1, (2, 64, 6))
    torques = rng.uniform(-5.0, 5.0, (64, 1))
    np.testing.assert_allclose(make().unwrapped.compute_reward(achieved, desired, {"force_est": torques}),
                               chip_reward(achieved, desired, torques, 0.05, 2e-2), rtol=1e-12)


def test_reward_counts_velocity_but_success_only_position():
    ag = np.array([[0.0, 0.0, 0.0, 0.06, 0.0, 0.0]])
    g = np.zeros((1, 6))
    assert chip_reward(ag, g, np.zeros((1, 1)), 0.05, 2e-2)[0] == -1.0
    assert chip_reward(ag * 0, g, np.array([[10.0]]), 0.05, 2e-2)[0] == pytest.approx(-0.2)


def test_a_k_lim_bound_out_of_range_is_refused():
    with pytest.raises(ValueError, match="k_lim_min"):
        make(k_lim_min=0)


@pytest.fixture(scope="module")
def demos():
    return record_demos(n=3, seed=0, max_attempts=60)


def test_scripted_demos_succeed(demos):
    assert len(demos) == 3 and demos.actions.shape == (3, 50, 3) and demos.obs.shape == (3, 51, 14)
    assert demos.info["is_success"][:, -1].all()
    assert demos.info["force_est"].shape == (3, 50, 1)


def test_augmented_demos_replay_to_the_same_states(demos):
    aug = augment_to_stiffness(demos)
    for i in range(len(aug)):
        env = make(control="stiffness", uncertainties=False)
        obs, _ = env.reset(seed=int(aug.episode_seed[i]))
        states = [obs["observation"]]
        for a in aug.actions[i]:
            states.append(env.step(a)[0]["observation"])
        np.testing.assert_array_equal(np.array(states), aug.obs[i])


def test_demos_cli(tmp_path):
    from scape.cli.demos import main

    out = tmp_path / "chip.npz"
    assert main(["--env", "chip", "--n", "1", "--out", str(out)]) == 0
    assert load_demos(out).metadata["env_id"] == ENV_ID


def test_one_env_step_is_twenty_physics_steps():
    env = make().unwrapped
    env.reset(seed=0)
    before = env.data.time
    env.step(np.zeros(5, np.float32))
    assert env.data.time - before == pytest.approx(20 * env.model.opt.timestep)
    assert env.dt == pytest.approx(0.04) and isinstance(env.model, mujoco.MjModel)


def test_chip_cli_short_training_exports_a_policy(tmp_path):
    """CI: one short epoch of Chip through the installed entry points, evaluated, and its
    Q-filter read by analysis/q_filter_rows.py."""
    import subprocess
    import sys
    from pathlib import Path

    scripts = Path(sys.executable).parent
    run = tmp_path / "run"
    cmd = [str(scripts / "scape-train"), "--env", "chip", "--epochs", "1", "--cycles", "2",
           "--batches", "3", "--test-episodes", "2", "--out", str(run), "--demos",
           str(tmp_path / "demos.npz"), "--no-progress", "--no-compile"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (run / "policy.pt").is_file()
    evaluated = subprocess.run([str(scripts / "scape-eval"), "--policy", str(run / "policy.pt"),
                                "--env", "chip", "--episodes", "2"],
                               capture_output=True, text=True, timeout=300)
    assert evaluated.returncode == 0 and "overall  success" in evaluated.stdout, evaluated.stderr
    rows = subprocess.run([sys.executable, str(Path(__file__).parents[1] / "analysis" /
                                               "q_filter_rows.py"), str(run), "--rows", "400"],
                          capture_output=True, text=True, timeout=300)
    assert rows.returncode == 0, rows.stderr[-2000:]
    table = {line[:34].strip(): line[34:].split() for line in rows.stdout.splitlines()[3:]}
    share = {name: float(values[0]) for name, values in table.items()}
    assert share["all"] == 1.0
    assert share["recorded goal"] + share["relabelled goal"] == pytest.approx(1.0, abs=0.011)
    assert all(0.0 <= float(values[1]) <= 1.0 for values in table.values())


def test_the_authors_goal_layout_and_force_estimate_are_options():
    """goal_includes_force: the wrist force joins the goal and the reward is the authors', a
    function of the goals alone; force_estimate reaches the C++ law."""
    env = gym.make("scape/Chip-v0", goal_includes_force=True, force_estimate="commanded",
                   uncertainties=False)
    obs, _ = env.reset(seed=0)
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (7,)
    assert env.unwrapped.controller.config.force_estimate == "commanded"
    for _ in range(5):
        obs, reward, _, _, _ = env.step(np.array([0.0, 0.0, 1.0, 0.0, 0.0], np.float32))  # press
    ag, g = obs["achieved_goal"], obs["desired_goal"]
    assert g[6] == 0.0 and ag[6] > 0.0                       # pressing reads positive
    assert reward == pytest.approx(env.unwrapped.compute_reward(ag, g, {}))
    expected = -float(np.linalg.norm(ag[:6] - g[:6]) >= 0.05) - 2.0 * max(ag[6], 0.0)
    assert reward == pytest.approx(expected)
