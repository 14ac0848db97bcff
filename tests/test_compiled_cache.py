"""Issue 23: the numba cache goes to a user cache folder (not the installed package), NUMBA_CACHE_DIR
overrides it, and a cold cache's first compile says so once."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from subprocess_env import package_pythonpath

pytest.importorskip("numba")

KERNEL = textwrap.dedent("""\
    from softjet_env import compiled

    @compiled.njit
    def add_one(x):
        return x + 1.0

    times = compiled.njit(nogil=True)(lambda x: x)  # the options form returns a decorator
""")
SCRIPT = textwrap.dedent("""\
    import numba
    from softjet_env import compiled
    import tinykernel
    assert tinykernel.add_one(1.0) == 2.0
    print(repr(numba.config.CACHE_DIR))  # restored: other libraries' caches do not move
    compiled.enabled(); compiled.enabled()
""")


def _run(tmp_path, **env_over):
    (tmp_path / "tinykernel.py").write_text(KERNEL)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "SOFTJET_COMPILED")}
    env.update(PYTHONPATH=package_pythonpath(tmp_path), **env_over)
    res = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return res


def test_kernels_are_cached_in_the_user_cache_folder_and_the_cold_cache_is_announced_once(tmp_path):
    xdg = tmp_path / "xdg"
    res = _run(tmp_path, XDG_CACHE_HOME=str(xdg))
    root = xdg / "softjet_env" / "numba"
    assert [p.name for p in root.glob("*/tinykernel.add_one-*.nbi")] != []
    assert not (tmp_path / "__pycache__").exists() or not list((tmp_path / "__pycache__").glob("*.nb*"))
    assert res.stdout.strip() == "''"
    assert res.stderr.splitlines() == [
        f"softjet_env: compiling the numba kernels on first use (about 10-20 s, once); they are cached in {root}"
        " (SOFTJET_COMPILED=0 runs without them)"]
    # a warm cache (the actuator kernels' index files there) says nothing
    (root / "physics_x").mkdir()
    (root / "physics_x" / "actuator_kernel.advance-1.py311.nbi").write_bytes(b"")
    assert _run(tmp_path, XDG_CACHE_HOME=str(xdg)).stderr == ""


def test_numba_cache_dir_overrides_the_folder(tmp_path):
    own = tmp_path / "own"
    res = _run(tmp_path, XDG_CACHE_HOME=str(tmp_path / "xdg"), NUMBA_CACHE_DIR=str(own))
    assert list(own.glob("*/tinykernel.add_one-*.nbi")) != []
    assert not (tmp_path / "xdg" / "softjet_env").exists()
    assert res.stderr.splitlines()[0].endswith(f"they are cached in {own} (SOFTJET_COMPILED=0 runs without them)")


def test_switched_off_kernels_say_nothing(tmp_path):
    assert _run(tmp_path, XDG_CACHE_HOME=str(tmp_path / "xdg"), SOFTJET_COMPILED="0").stderr == ""
