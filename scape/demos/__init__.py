"""Demonstrations: the ``.npz`` file format, recording a task's scripted position-control
episodes, and the paper's augmentation of them to stiffness control. The scripts themselves belong
to the tasks (``scape.tasks.<task>.demos``)."""
from scape.demos.augmentation import augment_to_stiffness
from scape.demos.recording import DemoScript, HeldStiffness, record_demos, record_episode
from scape.demos.schema import DemoSet, load_demos, read_demo_metadata, save_demos

__all__ = [
    "DemoScript",
    "DemoSet",
    "HeldStiffness",
    "augment_to_stiffness",
    "load_demos",
    "record_demos",
    "read_demo_metadata",
    "record_episode",
    "save_demos",
]
