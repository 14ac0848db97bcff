"""A task defined here, outside the package, plugs into SoftJet-v0 by one registration (issue 25
item 2): its option, episode parameter, observation entries (one a function of the vehicle's
state), reward terms, info and metrics work through gym.make, and it trains (a tiny PPO run),
evaluates and records through the public API with no change to the library."""

import math

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.envs.config import check_pair
from softjet_env.envs.tasks import SPEED_SCALE, ObservationEntry, Task, TaskOption, register_task, tasks_for
from softjet_env.envs.vehicles import InfoEntry
from softjet_env.errors import ParameterError

pytest.importorskip("stable_baselines3")

NAME = "plugin_pace"


def _pace_range(key, value):
    lo, hi = check_pair(key, value, "m/s")
    if not (0.0 <= lo <= hi <= 1.0):
        raise ParameterError(key, f"expected (low, high) m/s with 0 <= low <= high <= 1, got {value!r}")
    return lo, hi


class PaceTask(Task):
    """Swim at a pace drawn per episode: reward -|U_mean - pace| / 0.1 per step."""

    name = NAME
    vehicle = "surge"
    parameters = {"pace": SPEED_SCALE}
    observation_entries = (ObservationEntry("pace", "the episode's pace", "/ 0.1", "m/s"),
                           ObservationEntry("pace_error", "surge speed U minus the pace", "/ 0.1", "m/s"))
    reward_terms = ("reward_pace",)
    options = (TaskOption("pace_range", (0.03, 0.05), _pace_range, "(float, float)", "the paces drawn (m/s)"),)
    reward_doc = "-|U_mean - pace| / 0.1."
    info_entries = (InfoEntry("pace", "m/s", "the episode's pace", ""),)

    def __init__(self, config, n=1):
        super().__init__(config, n)
        self.pace_range = config.pace_range

    def draw(self, rng):
        lo, hi = self.pace_range
        return {"pace": float(rng.uniform(lo, hi)) if hi > lo else lo}

    def columns(self, state, params, m):
        pace = params["pace"]
        return [pace / SPEED_SCALE, (state.u - pace) / SPEED_SCALE]  # a function of the vehicle state

    def reward(self, s):
        r = -abs(s.dx / s.control_dt - s.params["pace"]) / SPEED_SCALE
        return r, {"reward_pace": r}

    def metrics(self, rollout):
        d = np.asarray(rollout["x"])[-1]
        return {"distance_m": d, "pace_m_s": np.asarray(rollout["pace"], dtype=float)}


@pytest.fixture
def plugin():
    register_task(PaceTask)
    yield PaceTask
    del tasks_for("surge")[NAME]


def test_the_plugin_task_runs_in_softjet_v0(plugin):
    env = gym.make("SoftJet-v0", task=NAME, pace_range=(0.04, 0.04), episode_seconds=1.0).unwrapped
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (9,) and info["pace"] == 0.04
    for _ in range(5):
        obs, r, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    u = info["x_velocity"]
    assert obs[7] == pytest.approx(0.4, rel=1e-6)
    assert obs[8] == pytest.approx((u - 0.04) / 0.1, rel=1e-5)
    assert r == info["reward_pace"] < 0
    with pytest.raises(ParameterError, match="pace_range"):  # its option is validated by its declaration
        gym.make("SoftJet-v0", task=NAME, pace_range=(0.5, 0.1))
    with pytest.raises(ParameterError, match="only the task 'plugin_pace' uses it"):
        gym.make("SoftJet-v0", task="cruise", pace_range=(0.01, 0.02))
    # the batched env and the float fast path agree on the plug-in's entries
    venv = gym.make_vec("SoftJet-v0", num_envs=1, vectorization_mode="vector_entry_point", task=NAME,
                        pace_range=(0.04, 0.04), episode_seconds=1.0)
    vobs, _ = venv.reset(seed=0)
    env.reset(seed=0)
    for _ in range(5):
        vobs, vr, *_ = venv.step(np.array([[0.5]], dtype=np.float32))
        obs, r, *_ = env.step(np.array([0.5], dtype=np.float32))
    np.testing.assert_allclose(vobs[0], obs, rtol=1e-6, atol=1e-7)
    assert vr[0] == pytest.approx(r, rel=1e-9)


TINY = """\
SoftJet-v0:
  n_timesteps: 128
  policy: 'MlpPolicy'
  n_envs: 2
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  env_kwargs:
    task: plugin_pace
    pace_range: [0.03, 0.05]
    episode_seconds: 1.0
  policy_kwargs: "dict(net_arch=dict(pi=[8], vf=[8]))"
"""


def test_the_plugin_task_trains_evaluates_and_records(plugin, tmp_path, headless_gl):
    from softjet_env.rl import evaluation, training
    from softjet_env.viz.evaluation_plots import write_evaluation
    from softjet_env.viz.video import record_rollout

    cfg = tmp_path / "ppo_pace.yaml"
    cfg.write_text(TINY)
    out = tmp_path / "run"
    summary = training.train(cfg, out=out, seed=1, progress_bar=False, tensorboard=False, eval_freq=0)
    assert summary["n_timesteps"] == 128 and (out / "model.zip").is_file()
    result = evaluation.evaluate(out / "model.zip", episodes=2, grid=2, two_speed_grid_points=2)
    report = result.report
    assert report["task"] == NAME  # from the run's information
    pol = report["policy_result"]
    assert len(pol["episode_return"]) == 2 and all(math.isfinite(r) for r in pol["episode_return"])
    # the task's own metrics: the paces the two episodes drew, within the option's range
    assert 0.03 <= pol["mean_pace_m_s"] <= 0.05 and math.isfinite(pol["mean_distance_m"])
    lines = evaluation.report_lines(report)
    assert f"task {NAME}, prototype3" in lines[0] and "pace_m_s" in lines[-1]
    written = write_evaluation(result, tmp_path / "eval", name="pace")
    assert {p.suffix for p in written} == {".json", ".png"}
    gif = record_rollout(tmp_path / "pace.gif", policy=out / "model.zip", seconds=0.5, width=64, height=48, fps=10)
    assert gif.is_file() and gif.stat().st_size > 0
