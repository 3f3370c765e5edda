"""Where the robot description and the MuJoCo models live, installed or in a source checkout."""
from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_root() -> Path:
    """Folder holding ``hardware/`` and ``sim/``: installed beside the package, or the repo root."""
    installed = _PACKAGE / "data"
    if (installed / "hardware").is_dir():
        return installed
    return _PACKAGE.parent


def hardware_dir(robot: str = "nufingers") -> Path:
    return data_root() / "hardware" / robot


def sim_dir(env: str = "nufingers") -> Path:
    return data_root() / "sim" / env
