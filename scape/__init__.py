"""SCAPE: learning stiffness control from augmented position-control experiences.

Importing the package checks that the C++ extension was built against the running mujoco and
registers the Gymnasium environments (``scape/NuFingers-v0``). Before it imports mujoco it picks
the OpenGL backend for headless rendering (``scape.rendering``: ``MUJOCO_GL`` if set, else EGL,
else OSMesa).
"""
from __future__ import annotations

from scape.cli.signals import quiet_start as _quiet_start

_quiet_start()  # a scape-* command stopped while this loads: one line, no traceback

from scape.rendering import choose_gl_backend as _choose_gl_backend  # noqa: E402

_choose_gl_backend()  # MUJOCO_GL (EGL, else OSMesa) before mujoco reads it at import

import mujoco as _mujoco  # noqa: E402 - loads libmujoco before the extension that links it

try:
    from scape import _core
except ImportError as error:  # pragma: no cover - depends on the installation
    raise ImportError(
        f"scape's C++ extension could not be loaded ({error}). Rebuild it with `make build` "
        "(or `pip install . --no-build-isolation`) in the environment that runs scape."
    ) from error

if _core.MUJOCO_BUILD_VERSION != _mujoco.__version__:
    raise ImportError(
        f"scape._core was built against mujoco {_core.MUJOCO_BUILD_VERSION} but mujoco "
        f"{_mujoco.__version__} is installed. Install mujoco=={_core.MUJOCO_BUILD_VERSION} or "
        "rebuild the extension with `make build`."
    )

__version__ = "0.1.0"

from scape.tasks import register_envs as _register_envs  # noqa: E402

_register_envs()
