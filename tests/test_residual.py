"""Residual policies (softjet_env.rl.residual): base controller + learned residual, trained, loaded, exported."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from softjet_env.envs.tasks import VEHICLE_OBSERVATION  # noqa: E402
from softjet_env.errors import ParameterError  # noqa: E402
from softjet_env.rl import training  # noqa: E402
from softjet_env.rl.numpy_policy import NumpyPolicy  # noqa: E402
from softjet_env.rl.policies import load_policy  # noqa: E402
from softjet_env.rl.residual import (  # noqa: E402
    MODEL_ATTRIBUTE,
    ResidualPolicy,
    make_base,
    make_residual_vec_env,
    parse_residual,
    prepare_model,
    residual_action,
    spec_of_zip,
)

ROOT = Path(__file__).resolve().parents[1]
LAW_JSON = ROOT / "assets" / "policies" / "optimized_efficient_cruise.json"
IDX = {e.name: i for i, e in enumerate(VEHICLE_OBSERVATION)}
N_OBS_EC = len(VEHICLE_OBSERVATION)  # efficient_cruise adds no entries

TINY_EC = """\
SoftJet-v0:
  n_timesteps: 256
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 64
  batch_size: 64
  n_epochs: 2
  learning_rate: !!float 3e-4
  env_kwargs:
    task: efficient_cruise
    episode_seconds: 1.0
  policy_kwargs: "dict(net_arch=dict(pi=[16], vf=[16]), log_std_init=-1.5)"
  residual: "dict(base='optimized_efficient_cruise', scale=0.3)"
"""

TINY_3D = """\
SoftJet3D-v0:
  n_timesteps: 256
  policy: 'MlpPolicy'
  n_envs: 2
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 64
  batch_size: 32
  train_freq: 1
  gradient_steps: 1
  env_kwargs:
    task: heading
    episode_seconds: 1.0
  policy_kwargs: "dict(net_arch=[16, 16])"
  residual: "dict(base='heading_controller', scale=0.5, gains=dict(k_psi=1.5), initial_log_std=-1.5)"
"""


def _obs_ec(alpha, taut) -> np.ndarray:
    o = np.zeros((len(alpha), N_OBS_EC))
    o[:, IDX["sin_crank_angle"]] = np.sin(alpha)
    o[:, IDX["cos_crank_angle"]] = np.cos(alpha)
    o[:, IDX["cable_taut"]] = taut
    return o


def _law_spec(scale=0.3, **kw):
    return parse_residual(dict(base="optimized_efficient_cruise", scale=scale, **kw), env_id="SoftJet-v0",
                          env_kwargs={"task": "efficient_cruise"})


class _Constant:
    """A stand-in network policy: always the same residual."""

    def __init__(self, r):
        self.r = np.asarray(r, dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        return np.tile(self.r, (np.atleast_2d(obs).shape[0], 1)), state


# -- the action mapping -----------------------------------------------------------------------------------
def test_crank_angle_base_and_mapping_against_a_hand_computation():
    law = json.loads(LAW_JSON.read_text())
    p, k = law["params"], law["bins"]
    assert k == 6 and len(p) == 12
    spec = _law_spec(0.3)
    assert spec["law"]["params"] == p and spec["law"]["bins"] == 6  # inline: the run needs no file
    # alpha 1.0 rad -> bin floor(6 / 2 pi) = 0; 2.5 -> floor(2.387) = 2; 5.0 (and -1.283 = 5.0 - 2 pi) -> 4
    alpha = np.array([1.0, 2.5, 5.0, 5.0 - 2 * math.pi])
    taut = np.array([0.0, 1.0, 1.0, 0.0])
    obs = _obs_ec(alpha, taut)
    want_base = np.array([p[0], p[6 + 2], p[6 + 4], p[4]])
    np.testing.assert_allclose(make_base(spec)(obs)[:, 0], want_base, rtol=0, atol=1e-15)
    r = np.array([[0.5], [-1.0], [0.2], [1.0]])
    pol = ResidualPolicy(_Constant([0.0]), spec)
    pol.residual = type("R", (), {"predict": lambda self, o, **kw: (r.astype(np.float32), None)})()
    a, _ = pol.predict(obs.astype(np.float32), deterministic=True)
    want = np.clip(want_base + 0.3 * r[:, 0].astype(np.float32), -1, 1)
    np.testing.assert_allclose(a[:, 0], want, atol=1e-6)
    assert a.dtype == np.float32 and a.shape == (4, 1)
    one, _ = ResidualPolicy(_Constant([0.5]), spec).predict(obs[1], deterministic=True)
    assert one.shape == (1,) and one[0] == pytest.approx(p[8] + 0.15, abs=1e-6)


def test_heading_controller_base_against_a_hand_computation():
    spec = parse_residual("dict(base='heading_controller', scale=0.3, gains=dict(k_psi=1.5, k_theta=0.5))",
                          env_id="SoftJet3D-v0", env_kwargs={"task": "waypoint"})
    names = spec["observation_names"]
    assert names[-3:] == ["goal_x", "goal_y", "goal_z"] and spec["gains"]["k_r"] == 2.0
    o = np.zeros(len(names))
    o[names.index("goal_x")], o[names.index("goal_y")], o[names.index("goal_z")] = 0.3, 0.1, -0.05
    o[names.index("r")] = 0.05
    e_psi, e_theta = math.atan2(0.1, 0.3), math.atan2(-0.05, math.hypot(0.3, 0.1))
    base = [1.0, -0.5 * e_theta, -(1.5 * e_psi - 2.0 * 0.05)]
    np.testing.assert_allclose(make_base(spec)(o)[0], base, atol=1e-7)
    a, _ = ResidualPolicy(_Constant([1.0, -1.0, 0.5]), spec).predict(o.astype(np.float32), deterministic=True)
    np.testing.assert_allclose(a, np.clip(np.add(base, [0.3, -0.3, 0.15]), -1, 1), atol=1e-6)
    assert a[0] == 1.0  # full crank + 0.3 clipped


def test_clipping_to_the_action_bounds():
    np.testing.assert_array_equal(residual_action([[0.9], [-0.9], [0.2]], [[1.0], [-1.0], [-1.0]], 0.3),
                                  [[1.0], [-1.0], [0.2 - 0.3]])
    # scale 2: a full residual overrides any base
    np.testing.assert_array_equal(residual_action([[-1.0, 1.0]], [[1.0, -1.0]], 2.0), [[1.0, -1.0]])


# -- config errors --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value, key, match", [
    ("dict(base='optimized_efficient_cruise', scale=0)", "residual.scale", r"0 < scale <= 2.*got 0"),
    ("dict(base='optimized_efficient_cruise', scale=2.5)", "residual.scale", "got 2.5"),
    ("dict(base='optimized_efficient_cruise', scale=-0.1)", "residual.scale", "got -0.1"),
    ("dict(base='optimized_efficient_cruise', scale='big')", "residual.scale", "got 'big'"),
    ("dict(base='optimized_efficient_cruise', scale=True)", "residual.scale", "got True"),
    ("dict(base='optimized_efficient_cruise')", "residual.scale", "required"),
    ("dict(scale=0.3)", "residual.base", "required"),
    ("dict(base='optimized_efficient_cruise', scale=0.3, sclae=1)", "residual.sclae", "unknown key 'sclae'"),
    ("dict(base='nope', scale=0.3)", "residual.base", "unknown base 'nope'.*optimized_efficient_cruise"),
    ("dict(base='ppo_cruise_run_info', scale=0.3)", "residual.base", "not a result JSON of softjet optimize"),
    ("dict(base='heading_controller', scale=0.3)", "residual.base", "SoftJet3D-v0"),
    ("dict(base='optimized_efficient_cruise', scale=0.3, gains=dict(k_psi=1))", "residual.gains", "only"),
    ("dict(base='optimized_efficient_cruise', scale=0.3, zero_init=1)", "residual.zero_init", "true or false"),
    ("dict(base='optimized_efficient_cruise', scale=0.3, initial_log_std=3)", "residual.initial_log_std", "got 3"),
    ("[1, 2]", "residual", "must evaluate to a dict"),
    ("dict(base=", "residual", "cannot evaluate"),
])
def test_config_errors_name_the_key_and_range(value, key, match):
    with pytest.raises(ParameterError, match=match) as err:
        parse_residual(value, env_id="SoftJet-v0", env_kwargs={"task": "efficient_cruise"})
    assert err.value.key == key


def test_3d_config_errors_and_periodic_law_refused(tmp_path):
    with pytest.raises(ParameterError, match="SoftJet-v0") as err:
        parse_residual(dict(base="optimized_efficient_cruise", scale=0.3), env_id="SoftJet3D-v0")
    assert err.value.key == "residual.base"
    with pytest.raises(ParameterError, match="unknown gain 'kpsi'") as err:
        parse_residual(dict(base="heading_controller", scale=0.3, gains={"kpsi": 1}), env_id="SoftJet3D-v0")
    assert err.value.key == "residual.gains.kpsi"
    law = json.loads(LAW_JSON.read_text())
    periodic = dict(law, law="periodic", bins=3, params=[0.1, 0.2, 0.3, 0.0])
    f = tmp_path / "periodic.json"
    f.write_text(json.dumps(periodic))
    with pytest.raises(ParameterError, match="periodic.*time since the episode started") as err:
        parse_residual(dict(base=str(f), scale=0.3), env_id="SoftJet-v0")
    assert err.value.key == "residual.base"
    # a law given by path works like the shipped name
    g = tmp_path / "mine.json"
    g.write_text(LAW_JSON.read_text())
    assert parse_residual(dict(base=str(g), scale=0.3))["law"] == _law_spec()["law"]


def test_config_residual_is_refused_before_anything_is_written(tmp_path):
    cfg = tmp_path / "ppo_bad.yaml"
    cfg.write_text(TINY_EC.replace("scale=0.3", "scale=3"))
    with pytest.raises(ParameterError, match="got 3"):
        training.train(cfg, out=tmp_path / "run", progress_bar=False, tensorboard=False)
    assert not (tmp_path / "run").exists()


# -- the training wrapper ----------------------------------------------------------------------------------
def test_vec_env_wrapper_steps_the_vehicles_with_base_plus_scaled_residual():
    from softjet_env.rl.sb3_vec_env import SoftJetVecEnv

    spec = _law_spec(0.4)
    kw = {"task": "efficient_cruise", "episode_seconds": 0.5}
    wrapped = make_residual_vec_env(SoftJetVecEnv(3, **kw), spec)
    plain = SoftJetVecEnv(3, **kw)
    wrapped.seed(7)
    plain.seed(7)
    o_w, o_p = wrapped.reset(), plain.reset()
    np.testing.assert_array_equal(o_w, o_p)
    rng = np.random.default_rng(0)
    base = make_base(spec)
    for step in range(14):  # 10 control steps per episode: crosses an autoreset
        r = rng.uniform(-1, 1, size=(3, 1)).astype(np.float32)
        base_before = base(o_p)  # the raw observation of the step before (after a reset, the new episode's)
        want = np.clip(base_before + 0.4 * r.astype(np.float64), -1, 1)
        o_w, rew_w, done_w, info_w = wrapped.step(r)
        o_p, rew_p, done_p, _ = plain.step(want.astype(np.float32))
        np.testing.assert_array_equal(o_w, o_p)
        np.testing.assert_array_equal(rew_w, rew_p)
        np.testing.assert_array_equal(done_w, done_p)
        np.testing.assert_array_equal(np.stack([i["base_action"] for i in info_w]), base_before)
        if step == 9:
            assert done_w.all()
    assert wrapped.action_space == plain.action_space


# -- untrained policies are the base ------------------------------------------------------------------------
def _fresh(algo: str, spec, n_envs=2, **kw):
    import stable_baselines3 as sb3

    venv = training.make_training_env(n_envs, {"task": "efficient_cruise", "episode_seconds": 0.5}, seed=0,
                                      normalize=True, normalize_kwargs={}, gamma=0.99, residual=spec)
    model = getattr(sb3, algo.upper())("MlpPolicy", venv, seed=0, device="cpu", **kw)
    prepare_model(model, spec)
    return model


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_untrained_zero_init_policy_is_exactly_the_base(algo):
    spec = _law_spec(0.3)
    model = _fresh(algo, spec)
    assert getattr(model, MODEL_ATTRIBUTE) == spec
    rng = np.random.default_rng(1)
    obs = _obs_ec(rng.uniform(0, 2 * math.pi, 500), rng.integers(0, 2, 500)).astype(np.float32)
    a, _ = ResidualPolicy(model, spec).predict(obs, deterministic=True)
    np.testing.assert_allclose(a, make_base(spec)(obs), rtol=0, atol=1e-7)  # SAC: tanh(0) = 0 exactly


def test_untrained_policy_without_zero_init_is_within_the_initial_output_scale():
    # SB3's PPO initialises the action layer orthogonally with gain 0.01: every row has norm 0.01,
    # so |mean| <= 0.01 |h| <= 0.01 sqrt(64) for 64 tanh units, and |a - base| <= scale x 0.08
    spec = _law_spec(0.3, zero_init=False)
    model = _fresh("ppo", spec, policy_kwargs={"net_arch": [64, 64]})
    w = model.policy.action_net.weight.detach().numpy()
    assert np.linalg.norm(w, axis=1) == pytest.approx([0.01], rel=1e-4)
    rng = np.random.default_rng(2)
    obs = _obs_ec(rng.uniform(0, 2 * math.pi, 500), rng.integers(0, 2, 500)).astype(np.float32)
    diff = ResidualPolicy(model, spec).predict(obs, deterministic=True)[0] - make_base(spec)(obs)
    assert np.max(np.abs(diff)) <= 0.3 * 0.01 * 8 + 1e-6
    assert np.max(np.abs(diff)) > 0  # not zero-initialised: the bound is the one that holds


def test_initial_log_std_sets_the_exploration_std():
    spec = _law_spec(0.3, initial_log_std=-1.5)
    ppo = _fresh("ppo", spec, n_steps=16, batch_size=16)
    np.testing.assert_allclose(ppo.policy.log_std.detach().numpy(), -1.5)
    sac = _fresh("sac", spec)
    import torch

    obs = torch.zeros(4, N_OBS_EC)
    _, log_std, _ = sac.policy.actor.get_action_dist_params(obs)
    np.testing.assert_allclose(log_std.detach().numpy(), -1.5)
    with pytest.raises(ParameterError, match="TD3 explores with action noise"):
        _fresh("td3", spec)


# -- train -> save -> load -> export -> numpy ----------------------------------------------------------------
@pytest.fixture(scope="module")
def ec_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("residual_ec")
    cfg = root / "ppo_tiny_residual.yaml"
    cfg.write_text(TINY_EC)
    summary = training.train(cfg, out=root / "run", seed=0, checkpoint_freq=128, progress_bar=False,
                             tensorboard=False)
    return root / "run", summary


def test_run_records_the_self_contained_spec_and_loads_as_residual_policy(ec_run, tmp_path):
    run, summary = ec_run
    info = json.loads((run / "run_info.json").read_text())
    law = json.loads(LAW_JSON.read_text())
    assert info["residual"]["law"]["params"] == law["params"] and info["residual"]["scale"] == 0.3
    assert info["residual"]["kind"] == "crank_angle" and "residual" not in info["hyperparams"].get("algo", {})
    assert spec_of_zip(run / "model.zip") == info["residual"]
    for ckpt in sorted((run / "checkpoints").glob("ppo_*_steps.zip")):
        assert spec_of_zip(ckpt) == info["residual"]
    pol = load_policy(run / "model.zip")
    assert isinstance(pol, ResidualPolicy) and pol.scale == 0.3
    # the zip alone (no run_info.json, no pkl beside it) is still the residual policy
    (tmp_path / "alone").mkdir()
    shutil.copy(run / "model.zip", tmp_path / "alone" / "m.zip")
    assert isinstance(load_policy(tmp_path / "alone" / "m.zip"), ResidualPolicy)


def test_numpy_export_equals_the_loaded_residual_policy_on_1000_observations(ec_run, tmp_path):
    from softjet_env.rl.export import check_observations, export_policy
    from softjet_env.rl.returns import episode_returns

    run, _ = ec_run
    pol = load_policy(run / "model.zip")
    with pytest.raises(ParameterError, match="--no-onnx") as err:
        export_policy(pol, tmp_path / "x", onnx=True)
    assert err.value.key == "onnx" and list(tmp_path.iterdir()) == []
    written = export_policy(run / "model.zip", tmp_path / "x", onnx=False, n_check=1000)
    npol = NumpyPolicy.load(written["npz"])
    assert npol.residual == pol.spec
    with np.load(written["npz"], allow_pickle=False) as z:
        assert json.loads(str(z["residual"]))["law"]["params"] == pol.spec["law"]["params"]
    obs = check_observations(pol, 1000, seed=3)
    a_sb3 = pol.predict(obs, deterministic=True)[0]
    a_np = npol.predict(obs)[0]
    assert a_np.shape == (1000, 1)
    np.testing.assert_allclose(a_np, a_sb3, rtol=0, atol=1e-5)
    # the actions differ from the network's alone: the base is applied
    assert np.max(np.abs(a_np - pol.residual.predict(obs, deterministic=True)[0])) > 0.1
    kw = {"task": "efficient_cruise", "episode_seconds": 1.0}
    r1 = episode_returns(pol, 2, env_kwargs=kw, seed=5)["return"]
    r2 = episode_returns(npol, 2, env_kwargs=kw, seed=5)["return"]
    np.testing.assert_allclose(r2, r1, rtol=1e-6, atol=1e-6)


def test_softjet_evaluate_runs_on_a_residual_zip(ec_run, capsys):
    from softjet_env.cli import main

    run, _ = ec_run
    assert main(["evaluate", "--policy", str(run / "model.zip"), "--task", "efficient_cruise", "--episodes", "1",
                 "--grid", "3", "--two-speed-grid", "2", "--json"]) == 0
    out = capsys.readouterr().out
    report = json.loads(out[out.index("{"):])
    assert np.isfinite(report["policy_result"]["mean_distance_m"])


def test_3d_heading_controller_residual_trains_exports_and_matches(tmp_path):
    from softjet_env.rl.export import check_observations, export_policy

    cfg = tmp_path / "sac_tiny_residual.yaml"
    cfg.write_text(TINY_3D)
    # one learning-curve evaluation of 2 episodes (the default: 20 of 8, most of the time)
    training.train(cfg, out=tmp_path / "run", seed=0, checkpoint_freq=10**6, progress_bar=False, tensorboard=False,
                   eval_freq=256, eval_episodes=2)
    pol = load_policy(tmp_path / "run" / "model.zip")
    assert isinstance(pol, ResidualPolicy) and pol.spec["gains"]["k_psi"] == 1.5 and pol.spec["task"] == "heading"
    written = export_policy(pol, tmp_path / "y", onnx=False, n_check=1000)
    obs = check_observations(pol, 1000, seed=4)
    np.testing.assert_allclose(NumpyPolicy.load(written["npz"]).predict(obs)[0], pol.predict(obs, deterministic=True)[0],
                               rtol=0, atol=1e-5)


RESIDUAL_CONFIGS = [("ppo_efficient_cruise_residual", "SoftJet-v0", "crank_angle"),
                    ("sac_efficient_cruise_residual", "SoftJet-v0", "crank_angle"),
                    ("ppo_waypoint_residual", "SoftJet3D-v0", "heading_controller"),
                    ("sac_waypoint_residual", "SoftJet3D-v0", "heading_controller"),
                    ("ppo_heading_residual", "SoftJet3D-v0", "heading_controller"),
                    ("sac_heading_residual", "SoftJet3D-v0", "heading_controller")]


@pytest.mark.parametrize("name, env_id, kind", RESIDUAL_CONFIGS)
def test_each_shipped_residual_config_trains_exports_and_evaluates(name, env_id, kind, tmp_path):
    from softjet_env.rl.export import export_policy
    from softjet_env.rl.returns import episode_returns

    assert training.config_env_id(name) == env_id
    task = training.load_config(name)["env_kwargs"]["task"]
    short = {"episode_seconds": 0.5}
    # The learning curve evaluates once on 2 episodes (tests/test_curves.py tests the curve): by
    # default, a twentieth of the run apart on 8 episodes, it was most of the time (SAC: every 5 steps).
    training.train(name, out=tmp_path / "run", seed=0, n_timesteps=100, n_envs=2, env_kwargs=short,
                   checkpoint_freq=10**6, progress_bar=False, tensorboard=False, eval_freq=100, eval_episodes=2)
    info = json.loads((tmp_path / "run" / "run_info.json").read_text())
    assert info["residual"]["kind"] == kind and info["residual"]["env_id"] == env_id
    pol = load_policy(tmp_path / "run" / "model.zip")
    assert isinstance(pol, ResidualPolicy)
    written = export_policy(pol, tmp_path / "run" / "model", onnx=False, n_check=1000)
    npol = load_policy(written["npz"])
    assert isinstance(npol, NumpyPolicy) and npol.residual == pol.spec
    kw = {"task": task, **short}
    r_sb3 = episode_returns(pol, 2, env_id=env_id, env_kwargs=kw, seed=4)["return"]
    r_np = episode_returns(npol, 2, env_id=env_id, env_kwargs=kw, seed=4)["return"]
    assert np.all(np.isfinite(r_sb3))
    np.testing.assert_allclose(r_np, r_sb3, rtol=1e-6, atol=1e-6)


def test_resume_keeps_the_spec_saved_in_the_zip(ec_run, tmp_path):
    run, summary = ec_run
    ckpt = sorted((run / "checkpoints").glob("ppo_*_steps.zip"))[0]
    out = tmp_path / "resumed"
    shutil.copytree(run, out)
    ckpt = out / "checkpoints" / ckpt.name
    spec = spec_of_zip(ckpt)
    s2 = training.train(resume=ckpt, n_timesteps=summary["num_timesteps"] + 128, progress_bar=False,
                        tensorboard=False, checkpoint_freq=10**6)
    assert s2["num_timesteps"] > summary["num_timesteps"]
    assert spec_of_zip(out / "model.zip") == spec
    assert json.loads((out / "run_info.json").read_text())["residual"] == spec
