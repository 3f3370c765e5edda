"""Shared by every test module: scape chooses the headless GL backend (EGL or OSMesa) before any
test module imports mujoco, which reads MUJOCO_GL once, at its own import."""
from scape.rendering import choose_gl_backend

choose_gl_backend()
