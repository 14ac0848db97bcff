"""The 6-DOF hull's prototype file keys: [hull] buoyancy_offset_mm, solid_volume_ml,
sway_added_mass_g, pitch_added_inertia_g_mm2 and the [nozzle] table (docs/MODEL_6DOF.md)."""

from __future__ import annotations

import copy
import math
import pickle
from pathlib import Path

import gymnasium as gym
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.errors import ParameterError
from softjet_env.physics.added_mass import spheroid_added_mass
from softjet_env.physics.free_hull import FreeHull
from softjet_env.prototypes.prototype import RHO_WATER, load_prototype, prototype_from_mapping
from softjet_env.prototypes.schema import prototype_to_toml
from softjet_env.sim.free_body import FreeBodyPhysics

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ASSETS = Path(__file__).resolve().parent.parent / "assets" / "prototypes"

# values in the file's units, and the SI value each must become
KEYS = {
    ("hull", "buoyancy_offset_mm"): (8.0, "cb_offset", 8e-3),
    ("hull", "solid_volume_ml"): (300.0, "solid_volume", 300e-6),
    ("hull", "sway_added_mass_g"): (250.0, "m22", 0.25),
    ("hull", "pitch_added_inertia_g_mm2"): (2.0e5, "m55", 2.0e-4),
    ("nozzle", "steerable"): (True, "steerable_nozzle", True),
    ("nozzle", "limit_deg"): (20.0, "nozzle_limit", math.radians(20.0)),
    ("nozzle", "time_constant_s"): (0.25, "nozzle_time_constant", 0.25),
    ("nozzle", "thrust_line_height_mm"): (-2.0, "thrust_line_height", -2e-3),
}


@pytest.fixture()
def p1_data():
    return tomllib.loads((ASSETS / "prototype1.toml").read_text(encoding="utf-8"))


def _with_all(data):
    data = copy.deepcopy(data)
    for (table, key), (value, _, _) in KEYS.items():
        data.setdefault(table, {})[key] = value
    return data


def test_defaults_without_the_keys():
    """The shipped files give none of the keys: FreeHull's documented defaults."""
    p = load_prototype("prototype1")
    assert dict(p.free_hull) == {}
    hull = FreeHull.from_prototype(p)
    a, b = 0.5 * p.shell_length, p.sections[0].radius
    lamb = spheroid_added_mass(a, b, RHO_WATER)
    assert hull.cb_offset == 5e-3
    assert hull.solid_volume == pytest.approx(p.mass / RHO_WATER, rel=1e-15)
    assert hull.added_mass == (p.added_mass, lamb.m22, lamb.m22, 0.0, lamb.m55, lamb.m55)
    assert hull.steerable_nozzle is False
    assert hull.nozzle_limit == pytest.approx(math.radians(30.0), rel=1e-15)
    assert hull.nozzle_time_constant == 0.1
    assert hull.thrust_line_height == 0.0


def test_keys_are_read_in_si(p1_data):
    p = prototype_from_mapping(_with_all(p1_data))
    for _, (_, si_key, si) in KEYS.items():
        assert p.free_hull[si_key] == pytest.approx(si, rel=1e-12)
    hull = FreeHull.from_prototype(p)
    assert hull.cb_offset == pytest.approx(8e-3, rel=1e-12)
    assert hull.solid_volume == pytest.approx(300e-6, rel=1e-12)
    assert hull.added_mass[1:3] == pytest.approx((0.25, 0.25), rel=1e-12)
    assert hull.added_mass[4:6] == pytest.approx((2e-4, 2e-4), rel=1e-12)
    assert hull.added_mass[0] == p.added_mass  # m11 stays X_AM
    assert hull.steerable_nozzle is True
    assert hull.nozzle_limit == pytest.approx(math.radians(20.0), rel=1e-12)
    assert hull.nozzle_time_constant == 0.25
    assert hull.nozzle_position == pytest.approx((-0.5 * p.shell_length, 0.0, -2e-3 - 8e-3), rel=1e-12)
    # V_s = 300 mL < M_th / rho = 333.5 mL: heavy by rho g (333.5 - 300) mL at every water volume
    excess = float(hull.mass(p.v_max)) * 9.81 - float(hull.buoyancy(p.v_max))
    assert excess == pytest.approx(RHO_WATER * 9.81 * 33.5e-6, rel=1e-9)


def test_keywords_override_the_file(p1_data):
    p = prototype_from_mapping(_with_all(p1_data))
    hull = FreeHull.from_prototype(p, cb_offset=0.002, m22=0.1, steerable_nozzle=False, nozzle_limit=0.2,
                                   thrust_line_height=0.001)
    assert hull.cb_offset == 0.002
    assert hull.added_mass[1] == 0.1
    assert hull.added_mass[4] == pytest.approx(2e-4, rel=1e-12)  # not overridden: the file's
    assert hull.steerable_nozzle is False
    assert hull.nozzle_limit == 0.2
    assert hull.nozzle_time_constant == 0.25
    assert hull.thrust_line_height == 0.001


def test_simulator_and_env_read_the_file(p1_data, tmp_path):
    data = copy.deepcopy(p1_data)
    data["hull"]["buoyancy_offset_mm"] = 8.0
    data["nozzle"] = {"steerable": False, "limit_deg": 20.0}
    path = tmp_path / "p1_6dof.toml"
    p = prototype_from_mapping(data)
    path.write_text(prototype_to_toml(p), encoding="utf-8")
    sim = FreeBodyPhysics(load_prototype(path))
    assert sim.hull.cb_offset == pytest.approx(8e-3, rel=1e-12)
    assert sim.servo.limit == pytest.approx(math.radians(20.0), rel=1e-12)
    assert sim.model.body_ipos[sim.hull_body][2] == pytest.approx(-8e-3, rel=1e-12)  # r_G in MuJoCo
    env = gym.make("SoftJet3D-v0", prototype=str(path), task="cruise").unwrapped
    assert env.config.hull.cb_offset == pytest.approx(8e-3, rel=1e-12)
    assert env.core.vehicle.steerable is False  # the file's fixed nozzle, not the env's default
    assert env.core.vehicle.nozzle_limit == pytest.approx(math.radians(20.0), rel=1e-12)
    over = gym.make("SoftJet3D-v0", prototype=str(path), task="cruise", steerable_nozzle=True, cb_offset=0.003).unwrapped
    assert over.core.vehicle.steerable is True and over.config.hull.cb_offset == 0.003
    default = gym.make("SoftJet3D-v0", prototype="prototype1", task="cruise").unwrapped
    assert default.core.vehicle.steerable is True  # the env's default without the key
    assert default.config.hull.cb_offset == 5e-3


def test_round_trip_and_pickle(p1_data):
    p = prototype_from_mapping(_with_all(p1_data))
    text = prototype_to_toml(p)
    assert "[nozzle]" in text and "buoyancy_offset_mm = 8.0" in text and "steerable = true" in text
    again = prototype_from_mapping(tomllib.loads(text))
    for key, value in p.free_hull.items():
        assert again.free_hull[key] == pytest.approx(value, rel=1e-12)
    copy_ = pickle.loads(pickle.dumps(p))
    assert dict(copy_.free_hull) == dict(p.free_hull)
    with pytest.raises(TypeError):
        p.free_hull["cb_offset"] = 0.0  # read-only


@pytest.mark.parametrize("table,key,value,words", [
    ("hull", "buoyancy_offset_mm", -1.0, ["[0, 100] mm", "-1 mm"]),
    ("hull", "buoyancy_offset_mm", 150.0, ["[0, 100] mm", "150 mm"]),
    ("hull", "solid_volume_ml", 0.0, ["(0, 100000] mL", "0 mL"]),
    ("hull", "sway_added_mass_g", -5.0, ["[0, 100000] g", "-5 g"]),
    ("hull", "pitch_added_inertia_g_mm2", -1.0, ["g mm^2", "-1 g mm^2"]),
    ("hull", "pitch_added_inertia_g_mm2", "big", ["expected a number"]),
    ("nozzle", "steerable", 1, ["true or false"]),
    ("nozzle", "limit_deg", 95.0, ["(0, 80] deg", "95 deg"]),
    ("nozzle", "time_constant_s", -0.1, ["[0, 10] s", "-0.1 s"]),
    ("nozzle", "thrust_line_height_mm", 200.0, ["[-100, 100] mm", "200 mm"]),
    ("nozzle", "thrust_line_height_mm", float("nan"), ["finite"]),
    ("nozzle", "angle_deg", 3.0, ["unknown key", "limit_deg"]),
])
def test_bad_values_name_the_key_in_its_units(p1_data, table, key, value, words):
    data = copy.deepcopy(p1_data)
    data.setdefault(table, {})[key] = value
    with pytest.raises(ParameterError) as exc:
        prototype_from_mapping(data)
    assert exc.value.key == f"{table}.{key}"
    for word in words:
        assert word in str(exc.value)


def test_bad_free_hull_mapping_on_replace():
    p = load_prototype("prototype1")
    with pytest.raises(ParameterError, match="nozzle.limit_deg"):
        p.replace(free_hull={"nozzle_limit": 2.0})
    with pytest.raises(ParameterError, match="free_hull.wobble"):
        p.replace(free_hull={"wobble": 1.0})
    assert p.replace(free_hull={"cb_offset": 0.01}).free_hull["cb_offset"] == 0.01


def test_env_thrust_line_option():
    env = gym.make("SoftJet3D-v0", prototype="prototype3", task="cruise", thrust_line_height=0.005).unwrapped
    assert env.config.hull.nozzle_position[2] == pytest.approx(0.0, abs=1e-15)  # on the hull's axis
    with pytest.raises(ParameterError, match="thrust_line_height"):
        gym.make("SoftJet3D-v0", prototype="prototype3", task="cruise", thrust_line_height=0.5)
