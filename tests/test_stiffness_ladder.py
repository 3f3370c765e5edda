"""The default demonstration rule: position-control demonstrations replayed on a stiffness
ladder, every replay kept with what happened in it."""
from __future__ import annotations

import numpy as np
import pytest

from scape.demos import augment_to_stiffness, replay_on_ladder, stiffness_ladder
from scape.demos.stiffness_ladder import rung_of_episodes
from scape.tasks import get_task


def test_the_ladder_is_geometric_from_k_max_to_the_floor():
    ladder = stiffness_ladder(0.04, 5)
    assert ladder[0] == 1.0 and ladder[-1] == pytest.approx(0.04)
    ratios = np.asarray(ladder[1:]) / np.asarray(ladder[:-1])
    np.testing.assert_allclose(ratios, ratios[0])
    assert stiffness_ladder(0.04, 1) == (1.0,)
    for floor, rungs in ((0.0, 5), (1.5, 5), (0.04, 0)):
        with pytest.raises(ValueError):
            stiffness_ladder(floor, rungs)


@pytest.fixture(scope="module")
def block_ladder():
    position = get_task("block").record_demos(3, 0)
    return position, replay_on_ladder(position, 5)


def test_every_demonstration_is_replayed_at_every_rung_and_kept(block_ladder):
    position, ladder = block_ladder
    assert len(ladder) == 3 * 5 and ladder.metadata["control"] == "stiffness"
    np.testing.assert_allclose(ladder.metadata["stiffness_ladder"], stiffness_ladder(0.04, 5))
    rungs = rung_of_episodes(ladder)
    # k reaches each rung and is held there (k / k_max is the second-last observation entry)
    np.testing.assert_allclose(ladder.obs[:, -1, -2], rungs, atol=1e-9)
    np.testing.assert_array_equal(ladder.episode_seed, np.tile(position.episode_seed, 5))
    assert sum(ladder.metadata["ladder_successes"]) == int(ladder.info["is_success"][:, -1].sum())


def test_the_top_rung_is_the_papers_augmentation(block_ladder):
    position, ladder = block_ladder
    paper = augment_to_stiffness(position)
    for name in ("obs", "actions", "rewards", "achieved_goal"):
        np.testing.assert_array_equal(getattr(ladder, name)[:3], getattr(paper, name))


def test_the_replays_record_what_the_stiffness_did(block_ladder):
    """The full close at k_max squeezes the 2 kg block above its 300 N limit; the next rung
    (0.45 k_max) holds it safely: the file tells the critic which is which."""
    _, ladder = block_ladder
    safe = ladder.info["is_safe"].all(axis=1).reshape(5, 3)
    assert not safe[0].any() and safe[1].all()


def test_only_position_control_demonstrations_are_replayed(block_ladder):
    _, ladder = block_ladder
    with pytest.raises(ValueError, match="only position-control demos"):
        replay_on_ladder(ladder, 5)
