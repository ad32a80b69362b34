"""Offscreen rendering to MP4 (dshumanoid.sim.render) and the head-less OpenGL choice (_gl)."""
import os

import numpy as np
import pytest

from dshumanoid.sim import VideoRecorder, _gl, launch_viewer, render_frame


@pytest.fixture(scope="module")
def gl_available():
    if not (os.environ.get("MUJOCO_GL") or _gl.has_display() or _gl.choose_gl_backend()):
        pytest.skip(f"no OpenGL back-end for MuJoCo on this machine: {_gl.gl_help()}")


def test_gl_backend_chosen_before_mujoco_import(monkeypatch):
    import mujoco  # noqa: F401  (already imported by dshumanoid.sim)

    if not _gl.has_display():
        # dshumanoid.sim set it (or the user did) before mujoco was imported
        assert os.environ.get("MUJOCO_GL") in ("egl", "osmesa", "glfw", "glx")
    monkeypatch.setenv("DISPLAY", ":99")
    assert _gl.choose_gl_backend() is None          # a display: GLFW, MuJoCo's default
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert _gl.choose_gl_backend() in ("egl", "osmesa", None)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert _gl.configure_gl() == "osmesa"          # the user's choice wins
    assert "libegl1" in _gl.gl_help() and "libosmesa6" in _gl.gl_help()


def _decode(path, width, height):
    """Frames of a video decoded by the ffmpeg that imageio-ffmpeg ships, and ffmpeg's stream info."""
    import subprocess

    import imageio_ffmpeg

    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    run = subprocess.run([ffmpeg, "-v", "info", "-i", os.fspath(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True)
    raw = np.frombuffer(run.stdout, dtype=np.uint8)
    assert raw.size % (width * height * 3) == 0
    return raw.reshape(-1, height, width, 3), run.stderr.decode(errors="replace")


def test_one_second_clip_is_a_valid_mp4(backend, gl_available, tmp_path):
    backend.reset()
    path = tmp_path / "clip.mp4"
    with VideoRecorder(backend.model, backend.data, path, fps=30, width=320, height=240) as rec:
        rec.capture()
        for _ in range(1000):
            backend.step()
            rec.capture()
    assert rec.frames == 31                        # t = 0, 1/30, ..., 1 s
    assert path.stat().st_size > 5000
    assert path.read_bytes()[4:8] == b"ftyp"       # ISO base media (MP4) container
    frames, info = _decode(path, 320, 240)
    assert "Video: h264" in info and "320x240" in info and "30 fps" in info, info
    assert len(frames) == 31
    first = frames[0]
    assert first.std() > 10
    # the iCub's red shells are in the picture
    red = (first[..., 0] > 120) & (first[..., 1] < 80) & (first[..., 2] < 80)
    assert red.sum() > 200


def test_render_frame_and_camera_errors(backend, gl_available):
    backend.reset()
    img = render_frame(backend.model, backend.data, width=160, height=120, camera="side", shadows=False)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8 and img.std() > 5
    free = render_frame(backend.model, backend.data, width=160, height=120, camera=None)
    assert free.shape == (120, 160, 3)
    with pytest.raises(ValueError, match="unknown camera 'back'"):
        render_frame(backend.model, backend.data, camera="back")
    with pytest.raises(ValueError, match="larger than the model's offscreen buffer"):
        render_frame(backend.model, backend.data, width=4000, height=3000)
    with pytest.raises(ValueError, match="fps"):
        VideoRecorder(backend.model, backend.data, "x.mp4", fps=0)


def test_viewer_needs_a_display(backend, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        launch_viewer(backend.model, backend.data)
