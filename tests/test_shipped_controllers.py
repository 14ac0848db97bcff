"""The residual controllers shipped in assets/policies (issue 16): their numpy exports equal the
zips, and the efficient_cruise, track and timed-waypoint controllers beat their yardsticks on
held-out vehicles.

Independent parts: the yardstick's return comes from the optimized law alone (no network), run in
the same batch; the numpy export is compared with stable-baselines3's own ``predict``. The return
of the shipped policy itself is a labelled pin (docs/TRAINING.md, "Results").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from softjet_env.rl.export import check_observations  # noqa: E402
from softjet_env.rl.numpy_policy import NumpyPolicy  # noqa: E402
from softjet_env.rl.policies import load_policy  # noqa: E402
from softjet_env.rl.residual import ResidualPolicy  # noqa: E402

POLICIES = Path(__file__).resolve().parents[1] / "assets" / "policies"
SHIPPED_RESIDUAL = sorted(p.stem for p in POLICIES.glob("*_residual.zip"))


def test_the_residual_controllers_are_shipped():
    assert {"sac_efficient_cruise_residual", "ppo_heading_residual", "sac_track_residual",
            "ppo_waypoint_timed_residual"} <= set(SHIPPED_RESIDUAL)


@pytest.mark.parametrize("name", SHIPPED_RESIDUAL)
def test_shipped_residual_npz_equals_its_zip_on_1000_observations(name):
    pol = load_policy(POLICIES / f"{name}.zip")
    assert isinstance(pol, ResidualPolicy)
    npol = NumpyPolicy.load(POLICIES / f"{name}.npz")
    assert npol.residual == pol.spec
    obs = check_observations(pol, 1000, seed=11)
    np.testing.assert_allclose(npol.predict(obs)[0], pol.predict(obs, deterministic=True)[0], rtol=0, atol=1e-5)


def test_shipped_efficient_cruise_controller_beats_the_optimized_law_it_starts_from():
    from softjet_env.rl.baselines import PolicyController
    from softjet_env.rl.rollouts import rollout_stacked

    pol = load_policy(POLICIES / "sac_efficient_cruise_residual.zip")
    law = load_policy(POLICIES / "optimized_efficient_cruise.json")
    ours, base = rollout_stacked([PolicyController(pol, 1), PolicyController(law, 1)], seeds=[10000, 10000],
                                 env_kwargs={"task": "efficient_cruise"}, record=False)
    # The law alone scores what `softjet optimize` recorded for it (its JSON's best_return).
    assert base["episode_return"][0] == pytest.approx(407.6246, abs=1e-3)
    # Pin: the shipped controller's nominal return, measured by eval/controllers_table.py (423.2).
    assert ours["episode_return"][0] == pytest.approx(423.2, abs=0.5)
    assert ours["episode_return"][0] > 1.03 * base["episode_return"][0]


def test_shipped_track_controller_beats_the_optimized_law_on_every_target():
    from softjet_env.rl.baselines import PolicyController
    from softjet_env.rl.rollouts import rollout_stacked

    pol = load_policy(POLICIES / "sac_track_residual.zip")
    law = load_policy(POLICIES / "optimized_track.json")
    seeds = [10000, 10001, 10002, 10003]  # held-out targets: training and selection saw none
    ours, base = rollout_stacked([PolicyController(pol, 4), PolicyController(law, 4)], seeds=seeds * 2,
                                 env_kwargs={"task": "track"}, record=False)
    # each target's return at least 20 above the law's (the law: -36 to -62 here)
    assert np.all(ours["episode_return"] > base["episode_return"] + 20.0)
    # Pin: measured when shipped (eval/controllers_table.py over 40 targets: -10.0 against -61.6).
    assert ours["episode_return"].mean() == pytest.approx(-13.145, abs=0.5)


def test_shipped_waypoint_controller_swims_the_timed_courses_faster_than_the_heading_controller():
    import gymnasium as gym

    from softjet_env.rl.heading_controller import HeadingController
    from softjet_env.rl.policies import policy_env_kwargs
    from softjet_env.rl.returns import episode_returns

    path = POLICIES / "ppo_waypoint_timed_residual.zip"
    kw = policy_env_kwargs(path)
    assert kw == {"task": "waypoint", "waypoint_time_cost": 10.0}
    pol = load_policy(path)
    seeds = list(range(10000, 10006))
    ours = episode_returns(pol, len(seeds), env_id="SoftJet3D-v0", env_kwargs=kw, seeds=seeds)["return"]
    env = gym.make("SoftJet3D-v0", **kw)
    base = episode_returns(HeadingController.for_env(env), len(seeds), env_id="SoftJet3D-v0", env_kwargs=kw,
                           seeds=seeds)["return"]
    assert np.all(ours >= base)  # on every course (the margin is small: +1 % over 50 courses)
    # Pin: measured when shipped (230.46 against the controller's 226.09 on these six courses).
    assert ours.mean() == pytest.approx(230.46, abs=0.5)


def test_evaluate_refuses_a_two_speed_grid_for_a_softjet3d_policy_before_loading_it(monkeypatch):
    from softjet_env.errors import ParameterError
    from softjet_env.rl import evaluation

    monkeypatch.setattr(evaluation, "load_policy", lambda *a, **k: pytest.fail("loaded before refusing"))
    with pytest.raises(ParameterError, match="SoftJet3D-v0 has no two-speed baseline") as err:
        evaluation.evaluate("ppo_heading_residual", episodes=1, grid=2, two_speed_grid_points=2)
    assert err.value.key == "two_speed_grid"
