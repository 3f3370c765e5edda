"""Videos and still frames of any environment that renders ``render_mode="rgb_array"``.

Nothing here knows a task: frames come from ``env.render()`` (an ``(H, W, 3)`` uint8 array).

- :class:`FrameRecorder`: a Gymnasium wrapper that keeps ``env.render()`` after ``reset`` and after
  every ``step`` while ``recording`` is true.
- :func:`check_video_path` / :func:`write_video`: GIF (Pillow, no other dependency). MP4 would need
  an encoder (ffmpeg through imageio or PyAV), which the project does not install.
- :func:`save_frames`: PNG stills.

Every problem with a path or the frames raises :class:`VideoError` with a one-line message.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import gymnasium as gym
import numpy as np

VIDEO_FORMATS = (".gif",)


class VideoError(ValueError):
    """A video or frame that cannot be written; the message is one line."""


def check_video_path(path: str | os.PathLike) -> Path:
    """The path as a Path if a video can be written there (known extension, writable folder)."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_FORMATS:
        raise VideoError(f"{path}: unknown video format {path.suffix or '(no extension)'!r}; "
                         f"use {', '.join(VIDEO_FORMATS)}")
    _check_writable_folder(path.parent, what=f"video {path}")
    if path.is_dir():
        raise VideoError(f"video {path}: is a folder")
    if path.exists() and not os.access(path, os.W_OK):
        raise VideoError(f"video {path}: exists and is not writable")
    return path


def _check_writable_folder(folder: Path, what: str) -> None:
    folder = folder if str(folder) else Path(".")
    if not folder.is_dir():
        raise VideoError(f"{what}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise VideoError(f"{what}: folder {folder} is not writable")


def _as_frames(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
    if len(frames) == 0:
        raise VideoError("no frames to write")
    out = []
    for i, frame in enumerate(frames):
        a = np.asarray(frame)
        if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8:
            raise VideoError(f"frame {i} has shape {a.shape} and dtype {a.dtype}; expected (H, W, 3) uint8 "
                             "(env.render() with render_mode='rgb_array')")
        out.append(a[..., :3])
    return out


def write_video(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Write ``frames`` as a looping animation at ``fps`` frames per second; returns the path."""
    from PIL import Image

    path = check_video_path(path)
    if not np.isfinite(fps) or fps <= 0:
        raise VideoError(f"fps = {fps!r} must be a positive number")
    images = [Image.fromarray(f) for f in _as_frames(frames)]
    duration_ms = max(20, int(round(1000.0 / fps)))  # GIF delays are in 10 ms; browsers clamp < 20 ms
    tmp = path.with_name(f".{path.name}.tmp")   # a stop mid-write leaves no half-written file
    try:
        images[0].save(tmp, format="GIF", save_all=True,
                       append_images=images[1:], duration=duration_ms, loop=0, optimize=False)
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        raise VideoError(f"video {path}: cannot be written ({error.strerror or error})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def save_frames(folder: str | os.PathLike, frames: Sequence[np.ndarray], names: Sequence[str]) -> list[Path]:
    """Write each frame as ``folder/name.png``; returns the paths."""
    from PIL import Image

    folder = Path(folder)
    _check_writable_folder(folder, what="frames")
    frames = _as_frames(frames)
    if len(names) != len(frames):
        raise VideoError(f"{len(frames)} frames but {len(names)} names")
    paths = []
    for frame, name in zip(frames, names):
        path = folder / f"{name}.png"
        try:
            Image.fromarray(frame).save(path, optimize=True)
        except OSError as error:
            raise VideoError(f"frame {path}: cannot be written ({error.strerror or error})") from None
        paths.append(path)
    return paths


def render_fps(env: gym.Env, default: float = 10.0) -> float:
    """The env's ``metadata["render_fps"]`` (its policy rate for SCAPE envs), else ``default``."""
    fps = (getattr(env, "metadata", None) or {}).get("render_fps")
    return float(fps) if fps else default


def check_renders(env: gym.Env) -> None:
    """Raise VideoError unless ``env`` was made with ``render_mode="rgb_array"``."""
    modes = (getattr(env, "metadata", None) or {}).get("render_modes", [])
    if "rgb_array" not in modes:
        raise VideoError(f"{env.spec.id if env.spec else type(env).__name__} does not render rgb_array "
                         f"(render_modes: {list(modes)})")
    if env.render_mode != "rgb_array":
        raise VideoError(f"the env was made with render_mode={env.render_mode!r}, not 'rgb_array'")


class FrameRecorder(gym.Wrapper):
    """Keeps ``env.render()`` after ``reset`` and after every ``step`` while ``recording`` is true
    (frames in ``self.frames``). The env must have been made with ``render_mode="rgb_array"``."""

    def __init__(self, env: gym.Env, recording: bool = True):
        check_renders(env)
        super().__init__(env)
        self.recording = recording
        self.frames: list[np.ndarray] = []

    def _grab(self) -> None:
        if not self.recording:
            return
        try:
            frame = self.env.render()
        except Exception as error:  # noqa: BLE001 - GL context errors come in many types
            from scape.rendering import gl_backend

            backend, why = gl_backend()
            message = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise VideoError(f"rendering failed with MUJOCO_GL={backend} ({why}): {message}") from None
        self.frames.append(np.asarray(frame))

    def reset(self, **kwargs):
        out = self.env.reset(**kwargs)
        self._grab()
        return out

    def step(self, action):
        out = self.env.step(action)
        self._grab()
        return out
