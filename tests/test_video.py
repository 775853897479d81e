"""`write_video`: H.264 MP4 through imageio-ffmpeg's ffmpeg, an animated GIF without one."""

import numpy as np
import pytest

from agents.evaluation import video

FPS = 10.0


def synthetic_frames(count: int = 30, height: int = 121, width: int = 160) -> list[np.ndarray]:
    """A bar sweeping over a gradient (odd height: the MP4 is padded to even sizes)."""
    gradient = np.linspace(0, 255, width, dtype=np.uint8)
    frames = []
    for i in range(count):
        frame = np.stack([np.tile(gradient, (height, 1))] * 3, axis=-1)
        frame[:, (5 * i) % width:(5 * i) % width + 8] = (200, 40, 40)
        frames.append(frame)
    return frames


def test_mp4_through_imageio_ffmpeg_is_much_smaller_than_the_gif(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    frames = synthetic_frames()
    mp4 = video.write_video(frames, str(tmp_path / "clip.mp4"), FPS)
    gif = video.write_video(frames, str(tmp_path / "clip.gif"), FPS)
    assert mp4 == str(tmp_path / "clip.mp4")
    with open(mp4, "rb") as f:
        header = f.read(12)
    assert header[4:8] == b"ftyp"  # an ISO base media file's first box
    assert (tmp_path / "clip.mp4").stat().st_size * 4 < (tmp_path / "clip.gif").stat().st_size
    assert gif.endswith(".gif")


def test_without_ffmpeg_an_mp4_request_writes_a_gif(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(video, "ffmpeg_executable", lambda: None)
    written = video.write_video(synthetic_frames(count=3), str(tmp_path / "clip.mp4"), FPS)
    assert written == str(tmp_path / "clip.gif")
    assert not (tmp_path / "clip.mp4").exists()
    with open(written, "rb") as f:
        assert f.read(6) == b"GIF89a"
    assert "pip install imageio-ffmpeg" in capsys.readouterr().out
