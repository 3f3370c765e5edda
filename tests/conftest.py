"""Shared by every test module: scape chooses the headless GL backend (EGL or OSMesa) before any
test module imports mujoco, which reads MUJOCO_GL once, at its own import; Stable-Baselines3's
log folders go under pytest's temporary directory."""
import pytest

from scape.rendering import choose_gl_backend

choose_gl_backend()


@pytest.fixture(autouse=True, scope="session")
def _sb3_log_folder(tmp_path_factory):
    """Stable-Baselines3 makes a log folder in the system's temporary directory at every learn()
    unless SB3_LOGDIR names one."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3")))
        yield
