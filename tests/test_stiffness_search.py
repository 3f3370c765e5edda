"""The default demonstrations: the script held at the stiffest rung of the ladder at which every
one of its episodes is safe, found by trying it (scape.demos.stiffness_search)."""
from __future__ import annotations

import numpy as np
import pytest

from scape.demos import DemoSet, save_demos, stiffness_ladder
from scape.demos.stiffness_search import episode_outcomes, find_held_stiffness
from scape.learner.demo_data import DemoError, load_for_training, record_task_demos
from scape.tasks import get_task


def _episodes(safe: list[bool], success: list[bool], steps: int = 4) -> DemoSet:
    """Episodes whose last step carries the outcome (a step before it is unsafe where unsafe)."""
    n = len(safe)
    is_safe = np.ones((n, steps), bool)
    is_safe[~np.asarray(safe), 1] = False
    is_success = np.zeros((n, steps), bool)
    is_success[:, -1] = success
    zeros = np.zeros((n, steps + 1, 2))
    return DemoSet(obs=zeros, achieved_goal=zeros[..., :1], desired_goal=zeros[..., :1],
                   actions=np.zeros((n, steps, 3)), rewards=np.zeros((n, steps)),
                   info={"is_safe": is_safe, "is_success": is_success},
                   episode_seed=np.arange(n), metadata={})


def test_the_stiffest_rung_at_which_every_episode_is_safe_is_chosen():
    ladder = stiffness_ladder(0.04, 5)
    unsafe_above = {ladder[0]: [True, False, False], ladder[1]: [True, True, False],
                    ladder[2]: [True, True, True]}
    tried = []

    def record(k: float) -> DemoSet:
        tried.append(k)
        return _episodes(unsafe_above[k], [True, True, k > 0.3])

    stiffness, rungs = find_held_stiffness(record, 0.04)
    assert stiffness == ladder[2] and tried == list(ladder[:3])    # stops at the first safe rung
    assert [(r["safe"], r["successes"], r["episodes"]) for r in rungs] == [(1, 3, 3), (2, 3, 3),
                                                                         (3, 2, 3)]
    safe, success = episode_outcomes(_episodes([True, False], [False, True]))
    assert safe.tolist() == [True, False] and success.tolist() == [False, True]


def test_a_ladder_without_a_safe_rung_is_one_line_naming_every_rung():
    with pytest.raises(ValueError) as error:
        find_held_stiffness(lambda k: _episodes([True, False], [True, True]), 0.04, rungs=3)
    message = str(error.value)
    assert "\n" not in message and "1/2 at 1, 1/2 at 0.2, 1/2 at 0.04 k_max" in message


def test_block_demonstrations_at_the_found_stiffness_are_those_held_there(tmp_path):
    """Cross-check on a real task: the found file holds the same episodes as the script held at
    the found value by hand (--demo-stiffness K), and the rungs tried; a run that asks for found
    demonstrations refuses a file held at a given stiffness."""
    block = get_task("block")
    found = record_task_demos(block, 3, 0, None, "found")
    search = found.metadata["stiffness_search"]
    assert found.metadata["held_stiffness"] == search[-1]["stiffness"] < 1.0
    assert search[-1]["safe"] == 3 and all(r["safe"] < 3 for r in search[:-1])
    held = record_task_demos(block, 3, 0, None, found.metadata["held_stiffness"])
    for name in ("obs", "actions", "rewards", "episode_seed"):
        np.testing.assert_array_equal(getattr(found, name), getattr(held, name))
    assert "stiffness_search" not in held.metadata
    path = save_demos(tmp_path / "held.npz", held)
    with pytest.raises(DemoError, match="not at a found stiffness"):
        load_for_training(path, augment=True, held_stiffness="found")
    position = save_demos(tmp_path / "position.npz", record_task_demos(block, 1, 0))
    with pytest.raises(DemoError, match="are position-control ones.*--demo-stiffness paper"):
        load_for_training(position, augment=True, held_stiffness="found")
    loaded = load_for_training(save_demos(tmp_path / "found.npz", found), augment=True,
                               held_stiffness="found")
    assert loaded["metadata"]["stiffness_search"] == search


def test_the_demonstrator_explores_the_stiffness_and_brings_k_back():
    """With stiffness exploration the held script's stiffness entries carry the learner's noise
    (seeded: the same file twice), its pose entries stay the script's, k leaves the held value
    and the feedback brings it back; the file says how it was recorded. Without it the
    stiffness entries are the exact hold (a_klim = 0 while k_lim = k_max)."""
    block, held = get_task("block"), 0.447
    clean = record_task_demos(block, 2, 0, None, held)
    explored = record_task_demos(block, 2, 0, None, held, stiffness_exploration=(0.1, 0.1))
    again = record_task_demos(block, 2, 0, None, held, stiffness_exploration=(0.1, 0.1))
    np.testing.assert_array_equal(explored.actions, again.actions)
    assert np.all(clean.actions[..., -1] == 0.0)
    k = explored.obs[..., -2]                                   # k / k_max, the observation's
    settled = k[:, 5:]
    assert np.abs(settled - held).max() > 0.05                  # the noise moved k off the hold
    assert np.abs(np.median(settled) - held) < 0.01             # and the feedback brought it back
    assert not np.allclose(explored.actions[..., -2:], clean.actions[..., -2:])
    assert explored.metadata["stiffness_exploration"] == {"noise": 0.1, "random": 0.1, "seed": 0}
    assert "stiffness_exploration" not in clean.metadata
    with pytest.raises(ValueError, match="needs a held stiffness"):
        record_task_demos(block, 1, 0, None, None, stiffness_exploration=(0.1, 0.1))
