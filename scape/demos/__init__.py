"""Scripted position-control demonstrations, their augmentation to stiffness control, and the
``.npz`` file format they are stored in."""
from scape.demos.augmentation import augment_to_stiffness
from scape.demos.schema import DemoSet, load_demos, save_demos
from scape.demos.scripted import NuFingersDemoScript, record_demos, record_episode

__all__ = [
    "DemoSet",
    "NuFingersDemoScript",
    "augment_to_stiffness",
    "load_demos",
    "record_demos",
    "record_episode",
    "save_demos",
]
