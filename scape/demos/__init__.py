"""Demonstrations: the ``.npz`` file format, recording a task's scripted position-control
episodes, the paper's augmentation of them to stiffness control, their replay on a stiffness
ladder, and the search of the ladder for the held stiffness of the default demonstrations
(``scape.demos.stiffness_search``). The scripts themselves belong
to the tasks (``scape.tasks.<task>.demos``)."""
from scape.demos.augmentation import augment_to_stiffness
from scape.demos.recording import DemoScript, HeldStiffness, record_demos, record_episode
from scape.demos.schema import DemoSet, load_demos, read_demo_metadata, save_demos
from scape.demos.stiffness_ladder import replay_on_ladder, stiffness_ladder

__all__ = [
    "DemoScript",
    "DemoSet",
    "HeldStiffness",
    "augment_to_stiffness",
    "load_demos",
    "record_demos",
    "read_demo_metadata",
    "record_episode",
    "replay_on_ladder",
    "save_demos",
    "stiffness_ladder",
]
