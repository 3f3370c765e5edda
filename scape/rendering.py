"""The OpenGL backend MuJoCo renders with (``MUJOCO_GL``), chosen in this one place.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so ``import scape`` calls
:func:`choose_gl_backend` before it imports mujoco. The rule:

1. ``MUJOCO_GL`` already set (by the user, e.g. ``glfw`` on a desktop or ``disable`` in the HIL VM):
   left as it is; else ``PYOPENGL_PLATFORM`` set to ``egl`` or ``osmesa``: the same (mujoco refuses
   a backend that PyOpenGL's platform contradicts);
2. else ``egl`` if an EGL device display can be initialised, the way ``mujoco.egl`` does it
   (``eglQueryDevicesEXT`` + ``eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT)`` +
   ``eglInitialize``): a GPU driver, or Mesa's software device (llvmpipe) on a headless machine;
3. else ``osmesa`` if ``libOSMesa`` loads (Mesa's off-screen software renderer);
4. else nothing is set and mujoco falls back to GLFW, which needs a display.

The probe uses ctypes only (no PyOpenGL, no context, no mujoco) and takes a few milliseconds.
Debian packages: ``libegl1 libegl-mesa0 libgl1-mesa-dri`` (EGL), ``libosmesa6`` (OSMesa); the
Makefile installs them. ``gl_backend()`` says what was chosen and why.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

_EGL_PLATFORM_DEVICE_EXT = 0x313F
_EGL_TRUE = 1

_choice: tuple[str | None, str] | None = None  # (MUJOCO_GL value, reason)


def _load(names: tuple[str, ...]) -> ctypes.CDLL | None:
    for name in names:
        try:
            return ctypes.CDLL(name)
        except OSError:
            continue
    found = ctypes.util.find_library(names[0].split(".so")[0].removeprefix("lib"))
    if found:
        try:
            return ctypes.CDLL(found)
        except OSError:
            return None
    return None


def egl_works() -> bool:
    """True if an EGL device display initialises (what ``MUJOCO_GL=egl`` needs)."""
    egl = _load(("libEGL.so.1", "libEGL.so"))
    if egl is None:
        return False
    try:
        get_proc = egl.eglGetProcAddress
        get_proc.restype = ctypes.c_void_p
        get_proc.argtypes = [ctypes.c_char_p]
        query_ptr = get_proc(b"eglQueryDevicesEXT")
        display_ptr = get_proc(b"eglGetPlatformDisplayEXT")
        if not query_ptr or not display_ptr:
            return False
        query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                                 ctypes.POINTER(ctypes.c_int))(query_ptr)
        get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                                       ctypes.c_void_p)(display_ptr)
        egl.eglInitialize.restype = ctypes.c_uint
        egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        egl.eglTerminate.restype = ctypes.c_uint
        egl.eglTerminate.argtypes = [ctypes.c_void_p]
        devices = (ctypes.c_void_p * 16)()
        count = ctypes.c_int(0)
        if query(16, devices, ctypes.byref(count)) != _EGL_TRUE:
            return False
        for i in range(count.value):
            display = get_display(_EGL_PLATFORM_DEVICE_EXT, devices[i], None)
            if display and egl.eglInitialize(display, None, None) == _EGL_TRUE:
                egl.eglTerminate(display)
                return True
    except (AttributeError, OSError):
        return False
    return False


def osmesa_works() -> bool:
    """True if libOSMesa loads (what ``MUJOCO_GL=osmesa`` needs)."""
    lib = _load(("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"))
    return lib is not None and hasattr(lib, "OSMesaCreateContextExt")


def choose_gl_backend() -> str | None:
    """Set ``MUJOCO_GL`` (if unset) to the first backend that works here; returns its value.

    Must run before the first ``import mujoco`` to have any effect (``import scape`` does that).
    """
    global _choice
    if _choice is not None:
        return _choice[0]
    user = os.environ.get("MUJOCO_GL")
    if user is not None:
        _choice = (user, "set by the user")
    elif os.environ.get("PYOPENGL_PLATFORM", "").lower() in ("egl", "osmesa"):
        # PyOpenGL's platform is fixed to one of them; mujoco refuses the other
        value = os.environ["PYOPENGL_PLATFORM"].lower()
        os.environ["MUJOCO_GL"] = value
        _choice = (value, f"PYOPENGL_PLATFORM={value} was set")
    elif "mujoco" in sys.modules:
        _choice = (None, "mujoco was imported before scape, with its default backend (GLFW)")
    elif egl_works():
        os.environ["MUJOCO_GL"] = "egl"
        _choice = ("egl", "an EGL device display initialises")
    elif osmesa_works():
        os.environ["MUJOCO_GL"] = "osmesa"
        _choice = ("osmesa", "no EGL device display; libOSMesa loads")
    else:
        _choice = (None, "neither EGL nor OSMesa works here (install libegl1 libegl-mesa0 "
                         "libgl1-mesa-dri or libosmesa6); mujoco falls back to GLFW, which needs a display")
    return _choice[0]


def gl_backend() -> tuple[str | None, str]:
    """(MUJOCO_GL in effect, why), e.g. ``("egl", "an EGL device display initialises")``."""
    choose_gl_backend()
    assert _choice is not None
    return _choice
