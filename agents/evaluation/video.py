"""Render one rollout offscreen, with the reference and measured contacts drawn underneath.

MP4 goes through imageio-ffmpeg's or PATH's ffmpeg, else (or for ``.gif``) an animated GIF
through Pillow; rendering needs an OpenGL backend (MUJOCO_GL=egl or osmesa).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from agents.evaluation.episode_batch import run_episode
from agents.evaluation.rollout import CONTROL_DT_S, EpisodeSpec, PolicyFn
from loco_suite.walkers.a1 import LEG_NAMES

CAMERA = "a1/tracking"
ROW_PX = 14
LABEL_PX = 24
REF_RGB = (70, 130, 200)


class RenderUnavailable(RuntimeError):
    """No OpenGL backend could render a frame."""


def contact_strip(refs: Sequence[np.ndarray], contacts: Sequence[np.ndarray], width: int,
                  window: int) -> np.ndarray:
    """(4 ROW_PX, width, 3) image of the last ``window`` steps, newest on the right: per foot
    the reference stance (blue, upper half) above the measured stance (black, lower half)."""
    image = np.full((4 * ROW_PX, width, 3), 255, dtype=np.uint8)
    ref = np.asarray(refs[-window:])
    act = np.asarray(contacts[-window:])
    plot_w = width - LABEL_PX
    cols = np.arange(plot_w)
    step = (cols * window // plot_w) - (window - len(ref))  # step shown in each column
    shown = step >= 0
    for j in range(4):
        top = j * ROW_PX
        ref_on = np.zeros(plot_w, bool)
        act_on = np.zeros(plot_w, bool)
        ref_on[shown] = ref[step[shown], j] > 0
        act_on[shown] = act[step[shown], j] > 0
        half = ROW_PX // 2
        image[top + 1:top + half, LABEL_PX:][:, ref_on] = REF_RGB
        image[top + half:top + ROW_PX - 1, LABEL_PX:][:, act_on] = 0
    canvas = Image.fromarray(image)
    draw = ImageDraw.Draw(canvas)
    for j, name in enumerate(LEG_NAMES):
        draw.text((2, j * ROW_PX + 1), name, fill=(0, 0, 0))
    return np.asarray(canvas)


def record_frames(spec: EpisodeSpec, policy: PolicyFn, width: int = 320, height: int = 240,
                  every: int = 2, window_s: float = 2.0) -> list[np.ndarray]:
    """One frame every ``every`` control steps: the camera view above the contact strip;
    RenderUnavailable, with the reason, at the first frame if this machine cannot render
    offscreen."""
    frames: list[np.ndarray] = []
    refs: list[np.ndarray] = []
    contacts: list[np.ndarray] = []
    window = int(round(window_s / CONTROL_DT_S))

    def on_step(env, ref: np.ndarray) -> None:
        refs.append(ref)
        contacts.append(np.asarray(env.task.walker.foot_contacts(env.physics)))
        if len(refs) % every == 0:
            view = (env.physics.render(height, width, camera_id=CAMERA) if frames
                    else _first_view(env.physics, width, height))
            frames.append(np.vstack([view, contact_strip(refs, contacts, width, window)]))

    run_episode(spec, policy, on_step=on_step)
    return frames


def _first_view(physics, width: int, height: int) -> np.ndarray:
    """The camera's first frame, or RenderUnavailable with the reason offscreen rendering
    failed (GL failures surface as many different exception types)."""
    try:
        return physics.render(height, width, camera_id=CAMERA)
    except Exception as error:
        raise RenderUnavailable(
            f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
            f"{error}. Install EGL or OSMesa, or set MUJOCO_GL=egl / osmesa.") from error


def ffmpeg_executable() -> str | None:
    """The ffmpeg to encode MP4 with: imageio-ffmpeg's, else ``ffmpeg`` on PATH, else None."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return shutil.which("ffmpeg")
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:  # its binary does not run here and no other ffmpeg was found
        return None


def write_video(frames: Sequence[np.ndarray], path: str, fps: float) -> str:
    """Write an H.264 MP4 through ffmpeg if asked and available, else a GIF; returns the path
    written (``.gif`` in place of ``.mp4`` when it fell back)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if path.endswith(".mp4"):
        ffmpeg = ffmpeg_executable()
        if ffmpeg is not None:
            h, w = frames[0].shape[:2]
            # yuv420p (what players decode) needs even sizes: pad odd ones by a pixel
            subprocess.run([ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo",
                            "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
                            "-c:v", "libx264", "-pix_fmt", "yuv420p",
                            "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", path],
                           input=b"".join(f.tobytes() for f in frames),
                           check=True)
            return path
        print("no ffmpeg found (pip install imageio-ffmpeg): writing an animated GIF instead "
              "of MP4")
        path = path[:-4] + ".gif"
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=int(round(1000 / fps)), loop=0)
    return path
