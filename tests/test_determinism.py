"""The same seed gives the same trajectory bit for bit: twice in one process, in two processes, and
after pickling or deepcopy mid-episode; for the single and the vector env, with and without domain
randomization (issue 10)."""

import copy
import hashlib
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from subprocess_env import package_pythonpath

import softjet_env  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
CASES = {"plain": {}, "randomized": {"domain_randomization": True, "reset_noise_scale": 0.5, "task": "track"}}
N = 3


def make_single(kw):
    return gym.make("SoftJet-v0", episode_seconds=1.0, **kw)


def make_vector(kw):
    return gym.make_vec("SoftJet-v0", num_envs=N, vectorization_mode="vector_entry_point",
                        episode_seconds=1.0, **kw)


def _actions(shape, steps=30):
    return np.random.default_rng(123).uniform(-1.1, 1.1, size=(steps, *shape)).astype(np.float32)


def rollout(env, seed, actions, start=None):
    """Observations and rewards of ``actions`` from a reset with ``seed`` (or from ``start``, an env
    already mid-episode) as one float64 array; episodes end and restart within the rollout."""
    out = []
    if start is None:
        obs, _ = env.reset(seed=seed)
        out.append(np.asarray(obs, np.float64).ravel())
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(np.concatenate([np.asarray(obs, np.float64).ravel(), np.atleast_1d(r).astype(np.float64)]))
        if np.ndim(term) == 0 and (term or trunc):
            obs, _ = env.reset()
            out.append(np.asarray(obs, np.float64).ravel())
    return np.concatenate(out)


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", ["single", "vector"])
def test_same_seed_same_trajectory_in_process_and_across_processes(kind, case, tmp_path):
    kw = CASES[case]
    make = make_single if kind == "single" else make_vector
    shape = (1,) if kind == "single" else (N, 1)
    acts = _actions(shape)
    a = rollout(make(kw), 7, acts)
    b = rollout(make(kw), 7, acts)
    np.testing.assert_array_equal(a, b)
    if kw:  # a draw depends on the seed (without randomization every seed starts from rest)
        assert not np.array_equal(a, rollout(make(kw), 8, acts))
    # The package under test (the installed wheel under `make test`, not the checkout: the checkout's
    # copy would also get numba's cache files written into it), from a folder outside the checkout.
    script = textwrap.dedent(f"""
        import sys
        sys.path[:0] = {package_pythonpath(ROOT / 'tests').split(os.pathsep)!r}
        import test_determinism as t
        make = t.make_single if {kind!r} == "single" else t.make_vector
        print(t._digest(t.rollout(make(t.CASES[{case!r}]), 7, t._actions({shape!r}))))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == _digest(a)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", ["single", "vector"])
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_copies_mid_episode_continue_bit_for_bit(kind, case, how):
    kw = CASES[case]
    env = (make_single if kind == "single" else make_vector)(kw)
    shape = (1,) if kind == "single" else (N, 1)
    acts = _actions(shape, steps=45)  # crosses an episode end (20 steps) after the copy
    rollout(env, 3, acts[:13])
    clone = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    a = rollout(env, None, acts[13:], start=True)
    b = rollout(clone, None, acts[13:], start=True)
    np.testing.assert_array_equal(a, b)
