"""Rendering mistakes are refused at construction; rgb_array finds a headless backend by itself (issue 9)."""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
from subprocess_env import package_pythonpath

import softjet_env  # noqa: F401
from softjet_env import ParameterError
from softjet_env.envs.rendering import choose_headless_backend, has_display

ROOT = Path(__file__).resolve().parents[1]


def _no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the display check applies on Linux")
def test_human_without_a_display_is_refused_before_glfw(monkeypatch):
    _no_display(monkeypatch)
    assert not has_display()
    with pytest.raises(ParameterError, match="no display.*rgb_array"):
        gym.make("SoftJet-v0", render_mode="human")
    # The vector env renders rgb_array only; human is refused there too, by name.
    with pytest.raises(ParameterError, match="render_mode"):
        gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", render_mode="human")


def test_unknown_camera_is_refused_at_construction_listing_the_cameras():
    with pytest.raises(ParameterError, match="unknown camera 'top'.*track, side"):
        gym.make("SoftJet-v0", camera_name="top")
    with pytest.raises(ParameterError, match="camera_name"):
        gym.make_vec("SoftJet-v0", num_envs=2, vectorization_mode="vector_entry_point", camera_name="top")


@pytest.mark.parametrize(("key", "value"), [("width", -5), ("width", 0), ("height", 961), ("width", 1281),
                                            ("height", 1.5)])
def test_frame_size_is_checked_at_construction(key, value):
    with pytest.raises(ParameterError, match=key) as err:
        gym.make("SoftJet-v0", render_mode="rgb_array", **{key: value})
    assert repr(value) in str(err.value)


def test_the_largest_allowed_frame_renders():
    env = gym.make("SoftJet-v0", render_mode="rgb_array", width=1280, height=960)
    env.reset(seed=0)
    try:
        frame = env.render()
    except RuntimeError as exc:  # pragma: no cover - no OpenGL at all on this machine
        pytest.skip(str(exc))
    assert frame.shape == (960, 1280, 3)
    env.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="EGL is the Linux headless backend")
def test_choose_headless_backend_sets_egl_only_when_unset(monkeypatch):
    _no_display(monkeypatch)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert choose_headless_backend() == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    assert choose_headless_backend() == "egl" and os.environ["MUJOCO_GL"] == "egl"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="EGL is the Linux headless backend")
def test_rgb_array_without_mujoco_gl_and_display_renders_headless(tmp_path):
    """In a fresh interpreter without MUJOCO_GL, DISPLAY or WAYLAND_DISPLAY (as a user's script)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = package_pythonpath()
    script = (
        "import gymnasium as gym, numpy as np, os, softjet_env\n"
        "e = gym.make('SoftJet-v0', render_mode='rgb_array', width=80, height=60)\n"
        "e.reset(seed=0)\n"
        "e.step(np.array([0.5], np.float32))\n"
        "f = e.render()\n"
        "print(f.shape, f.dtype, float(f.std()) > 5.0, os.environ.get('MUJOCO_GL'))\n"
    )
    # cwd outside the checkout: `python -c` puts the cwd first on sys.path, and the checkout's
    # package would be imported instead of the installed wheel under `make test`.
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "(60, 80, 3) uint8 True egl"
