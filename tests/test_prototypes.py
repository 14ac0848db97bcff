"""Prototype files, their SI conversion and validation, the ejected volume (eq 5) and calibration.

Paper numbers (docs/MODEL.md sections 6 and 7, the paper's tables and measurements) are typed in here, not read from the files under test.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from softjet_env import ParameterError, Prototype, load_prototype
from softjet_env.limits import MAX_PULSE_RATE_PPS, PROTOTYPE_BOUNDS
from softjet_env.paper.table_calibration import (
    calibrate_loaded_speed,
    calibrate_prototype,
    calibrate_stretch,
    steady_pulse_rate,
)
from softjet_env.physics.actuator import Actuator
from softjet_env.prototypes.prototype import prototype_from_mapping

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ASSETS = Path(__file__).resolve().parent.parent / "assets" / "prototypes"
NAMES = ("prototype1", "prototype2", "prototype3")
PAPER_MAX_EJECTED_ML = {"prototype1": 59.0, "prototype2": 100.0, "prototype3": 120.0}
P3_TEST_OMEGA = 7.65  # rad/s, the paper's simulated 1.13 pps test of Prototype-3
P3_TEST_RATE = 1.13  # pps


@pytest.fixture(scope="module")
def protos():
    return {name: load_prototype(name) for name in NAMES}


@pytest.fixture(scope="module")
def p3(protos):
    return protos["prototype3"]


@pytest.fixture()
def p3_data():
    """A fresh parsed copy of prototype3.toml to edit."""
    return tomllib.loads((ASSETS / "prototype3.toml").read_text(encoding="utf-8"))


# -- SI conversion ---------------------------------------------------------------------------
def test_prototype3_is_converted_to_si(p3):
    assert p3.name == "prototype3"
    assert p3.crank_length == pytest.approx(0.013, rel=1e-12)
    assert p3.v_e == pytest.approx(0.10, rel=1e-12)  # 10 cm/s^2
    assert p3.v_max == pytest.approx(330e-6, rel=1e-12)
    assert p3.nozzle_area == pytest.approx(706.9e-6, rel=1e-12)
    assert p3.mass == pytest.approx(0.336, rel=1e-12)
    assert p3.added_mass == pytest.approx(0.1027, rel=1e-12)
    assert p3.shell_length == pytest.approx(0.160, rel=1e-12)
    assert (p3.c_f_out, p3.c_f_in, p3.c_d) == (0.95, 0.6, 1.2)
    assert len(p3.sections) == 4
    s0 = p3.sections[0]
    assert s0.radius == pytest.approx(0.03263, rel=1e-12)
    assert s0.axial_extent == pytest.approx(0.037, rel=1e-12)
    assert s0.pulley == pytest.approx((0.0, 0.029367), rel=1e-12)
    assert s0.cable_angles_deg == (0.0, 180.0, 210.0, 270.0, 330.0)
    assert s0.fixed_angles_deg == (60.0, 120.0)
    assert p3.paper["max_ejected_volume_ml"] == pytest.approx(120e-6, rel=1e-12)  # m^3 now
    assert p3.paper["validation_frequencies_pps"] == pytest.approx((0.88, 1.13))
    assert p3.motor_range_pps == pytest.approx((0.88, 1.5))
    assert p3.a_ref == pytest.approx(math.pi * 0.03263**2, rel=1e-12)


def test_derived_quantities_follow_the_closed_forms(protos):
    for p in protos.values():
        eps_max = 2.0 * p.c_s * p.crank_length
        t_refill = math.sqrt(eps_max / p.v_e)
        assert p.eps_max == pytest.approx(eps_max, rel=1e-12)
        assert p.refill_time == pytest.approx(t_refill, rel=1e-12)
        assert p.f_sync == pytest.approx(1.0 / (2.0 * t_refill), rel=1e-12)
        assert p.omega_sync == pytest.approx(math.pi / t_refill, rel=1e-12)
        for omega in (0.5, 7.65, 20.0):
            f = omega / (math.pi * (1.0 + 1.0 / p.c_tau))
            assert float(p.pulse_rate(omega)) == pytest.approx(f, rel=1e-12)
            assert float(p.omega_for_pulse_rate(f)) == pytest.approx(omega, rel=1e-12)
        assert p.eps_max <= p.geometric_limit


# -- ejected volume (eq 5) --------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_max_ejected_volume_matches_paper(protos, name):
    p = protos[name]
    paper = PAPER_MAX_EJECTED_ML[name] * 1e-6
    assert p.max_ejected_volume == pytest.approx(paper, rel=1e-9)  # C_s calibrated to it; measured <= 8.7e-11
    assert p.paper["max_ejected_volume_ml"] == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_ejected_volume_is_the_sum_over_sections(protos, name):
    p = protos[name]
    eps = np.linspace(0.0, p.eps_max, 37)
    expected = sum(
        spec.axial_extent * (cs.direct_area(0.0) - cs.direct_area(eps))
        for spec, cs in zip(p.sections, p.cross_sections, strict=True)
    )
    np.testing.assert_allclose(p.ejected_volume(eps), expected, rtol=1e-6, atol=1e-6 * p.max_ejected_volume)
    np.testing.assert_allclose(p.water_volume(eps), p.v_max - expected, rtol=1e-9)
    # d(dV)/deps against a finite difference of the direct sum
    e = eps[1:-1]
    h = 1e-7
    fd = sum(
        spec.axial_extent * (cs.direct_area(e - h) - cs.direct_area(e + h)) / (2 * h)
        for spec, cs in zip(p.sections, p.cross_sections, strict=True)
    )
    np.testing.assert_allclose(p.dejected_volume_deps(e), fd, rtol=1e-4, atol=1e-5 * np.max(fd))


@pytest.mark.parametrize("name", NAMES)
def test_water_volume_stays_positive(protos, name):
    p = protos[name]
    eps = np.linspace(0.0, p.eps_max, 2001)
    v = p.water_volume(eps)
    assert float(v[0]) == pytest.approx(p.v_max, rel=1e-12)
    assert np.all(v > 0.0)
    assert np.all(np.diff(v) <= 1e-15)  # water only leaves as the shell contracts
    assert float(v[-1]) == pytest.approx(p.v_max - PAPER_MAX_EJECTED_ML[name] * 1e-6, rel=1e-9)  # measured <= 5e-11


# -- calibration -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_calibrate_stretch_reproduces_stored_coefficient(protos, name):
    p = protos[name]
    c_s = calibrate_stretch(p, PAPER_MAX_EJECTED_ML[name] * 1e-6)
    assert c_s == pytest.approx(p.c_s, rel=1e-9)  # the file's 10 digits; measured 7e-11
    # and that C_s does eject the paper's volume
    q = p.replace(c_s=c_s)
    assert q.max_ejected_volume == pytest.approx(PAPER_MAX_EJECTED_ML[name] * 1e-6, rel=1e-7)


def test_calibrate_stretch_refuses_unreachable_volume(p3):
    with pytest.raises(ParameterError) as exc:
        calibrate_stretch(p3, p3.v_max)
    assert exc.value.key == "max_ejected_volume"
    assert "mL" in str(exc.value)


def test_prototype3_c_tau_calibration_on_the_simulated_actuator(p3):
    # The simulated actuator's steady pulse rate at P3's test speed is the paper's 1.13 pps
    # (measured 1.1300000145), and the calibration, run on the simulated actuator, recovers the
    # stored C_tau (measured 2.6e-12; brentq's xtol is 1e-7).
    rate = steady_pulse_rate(p3, P3_TEST_OMEGA)
    assert rate == pytest.approx(P3_TEST_RATE, abs=1e-6)
    c_tau = calibrate_loaded_speed(p3, P3_TEST_OMEGA, P3_TEST_RATE)
    assert c_tau == pytest.approx(p3.c_tau, rel=1e-7)
    # No idle at 7.65 rad/s: the simulation must then give the no-idle pulse rate
    # f = omega / (pi (1 + 1/C_tau)) (docs/MODEL.md section 8); measured 2.4e-8 relative.
    assert c_tau == pytest.approx(1.0 / (P3_TEST_OMEGA / (math.pi * P3_TEST_RATE) - 1.0), rel=1e-6)


def test_prototype3_does_not_idle_at_its_test_speed(p3):
    # The release half-turn at 7.65 rad/s (pi / 7.65 s) outlasts the refill time, so the cable
    # is taut again before alpha = 2 pi and no slack wait accrues.
    assert math.pi / P3_TEST_OMEGA > p3.refill_time
    act = Actuator(p3, 1, motor_time_constant=0.0)
    for _ in range(200):
        act.advance(P3_TEST_OMEGA, 1e-3, 50)
    assert act.idle_time[0] == 0.0
    t_loaded = math.pi / (p3.c_tau * P3_TEST_OMEGA)
    period = t_loaded + math.pi / P3_TEST_OMEGA
    assert act.pulses[0] == int((10.0 - t_loaded) // period) + 1  # one pulse per release


def test_calibrate_loaded_speed_refuses_impossible_rate(p3):
    with pytest.raises(ParameterError) as exc:
        calibrate_loaded_speed(p3, P3_TEST_OMEGA, 2.0)  # needs C_tau > 1
    assert exc.value.key == "pulse_rate"


def test_calibrate_prototype_shares_prototype3_loaded_speed(protos, p3):
    p1 = protos["prototype1"].replace(c_s=0.5, c_tau=0.5)
    cal = calibrate_prototype(p1, c_tau_from=p3)
    assert cal.c_tau == p3.c_tau
    assert cal.c_s == pytest.approx(protos["prototype1"].c_s, rel=1e-6)
    # without a source of C_tau it is left alone
    assert calibrate_prototype(p1).c_tau == 0.5


# -- loading ----------------------------------------------------------------------------------
def test_load_by_name_and_by_path(tmp_path, p3):
    copy_path = tmp_path / "my_vehicle.toml"
    shutil.copy(ASSETS / "prototype3.toml", copy_path)
    by_path = load_prototype(copy_path)
    by_str = load_prototype(str(copy_path))
    assert by_path == p3 and by_str == p3
    assert by_path.source == str(copy_path)
    assert by_path.max_ejected_volume == pytest.approx(p3.max_ejected_volume, rel=1e-12)
    assert load_prototype(p3) is p3


def test_unknown_prototype_names_the_choices(tmp_path):
    with pytest.raises(ParameterError) as exc:
        load_prototype("prototype9")
    assert exc.value.key == "prototype"
    assert "prototype3" in str(exc.value)
    with pytest.raises(ParameterError) as exc:
        load_prototype(tmp_path / "missing.toml")
    assert exc.value.key == "prototype"


def test_prototype_is_immutable(p3):
    with pytest.raises(dataclasses.FrozenInstanceError):
        p3.c_s = 0.1
    with pytest.raises(dataclasses.FrozenInstanceError):
        p3.sections[0].radius = 0.1
    with pytest.raises(TypeError):
        p3.sections[0].cable_angles_deg[0] = 5.0  # tuples
    q = p3.replace(c_d=2.0)
    assert q.c_d == 2.0 and p3.c_d == 1.2
    assert isinstance(q, Prototype) and q != p3


def test_paper_mapping_is_read_only(p3):
    q = p3.replace(c_d=2.0)
    with pytest.raises(TypeError):
        q.paper["max_ejected_volume_ml"] = 1.0
    assert p3.paper["max_ejected_volume_ml"] == pytest.approx(120e-6)


def test_replace_validates(p3):
    with pytest.raises(ParameterError) as exc:
        p3.replace(c_s=2.0)
    assert exc.value.key == "shell.stretch_coefficient"
    with pytest.raises(ParameterError) as exc:
        p3.replace(c_tau=1.5)
    assert exc.value.key == "crank.loaded_speed_factor"
    assert "(0, 1]" in str(exc.value)
    with pytest.raises(ParameterError) as exc:
        p3.replace(mass=-1.0)
    assert exc.value.key == "hull.mass_g"


# -- validation errors -------------------------------------------------------------------------
def _set(path, value):
    def edit(d):
        node = d
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value
    return edit


def _del(path):
    def edit(d):
        node = d
        for part in path[:-1]:
            node = node[part]
        del node[path[-1]]
    return edit


CASES = [
    # unknown keys and tables
    ("unknown-key", _set(["hull", "colour"], "red"), "hull.colour", ["unknown key", "mass_g"]),
    ("unknown-section-key", _set(["section", 1, "bogus"], 1.0), "section[1].bogus", ["unknown key", "radius_mm"]),
    ("unknown-table", _set(["engine"], {"power_w": 5.0}), "engine", ["unknown table", "crank"]),
    ("unknown-top-key", _set(["colour"], "red"), "colour", ["unknown key", "name"]),
    # missing keys and tables
    ("missing-key", _del(["hull", "mass_g"]), "hull.mass_g", ["missing"]),
    ("missing-crank-length", _del(["crank", "length_mm"]), "crank.length_mm", ["missing"]),
    ("missing-section-key", _del(["section", 2, "pulley_mm"]), "section[2].pulley_mm", ["missing"]),
    ("missing-name", _del(["name"]), "name", ["missing"]),
    ("missing-table", _del(["jet"]), "jet", ["missing", "[jet]"]),
    ("missing-sections", _del(["section"]), "section", ["[[section]]"]),
    # non-positive lengths and masses
    ("zero-crank", _set(["crank", "length_mm"], 0.0), "crank.length_mm", ["(0, 500] mm", "got 0 mm"]),
    ("negative-crank", _set(["crank", "length_mm"], -13.0), "crank.length_mm", ["(0, 500] mm", "got -13 mm"]),
    ("zero-radius", _set(["section", 0, "radius_mm"], 0.0), "section[0].radius_mm", ["(0, 1000] mm", "got 0 mm"]),
    ("negative-radius", _set(["section", 0, "radius_mm"], -5.0), "section[0].radius_mm", ["(0, 1000] mm", "got -5 mm"]),
    ("zero-extent", _set(["section", 3, "axial_extent_mm"], 0.0), "section[3].axial_extent_mm", ["(0, 5000] mm", "got 0 mm"]),
    ("zero-mass", _set(["hull", "mass_g"], 0.0), "hull.mass_g", ["(0, 100000] g", "got 0 g"]),
    ("negative-mass", _set(["hull", "mass_g"], -336.0), "hull.mass_g", ["(0, 100000] g", "got -336 g"]),
    ("negative-added-mass", _set(["hull", "added_mass_g"], -1.0), "hull.added_mass_g", ["[0, 100000] g", "got -1 g"]),
    ("zero-nozzle", _set(["jet", "nozzle_area_mm2"], 0.0), "jet.nozzle_area_mm2", ["[1, 100000] mm^2", "got 0 mm^2"]),
    ("zero-inflation", _set(["shell", "inflation_coefficient_cm_per_s2"], 0.0),
     "shell.inflation_coefficient_cm_per_s2", ["(0, 10000] cm/s^2", "got 0 cm/s^2"]),
    ("c-tau-above-one", _set(["crank", "loaded_speed_factor"], 1.2), "crank.loaded_speed_factor", ["(0, 1]", "got 1.2"]),
    ("c-f-zero", _set(["jet", "outflow_coefficient"], 0.0), "jet.outflow_coefficient", ["(0, 1]", "got 0.0"]),
    # angles
    ("unordered-angles", _set(["section", 1, "cable_angles_deg"], [0.0, 210.0, 180.0, 270.0, 330.0]),
     "section[1].cable_angles_deg", ["strictly increasing"]),
    ("duplicate-angles", _set(["section", 2, "cable_angles_deg"], [0.0, 180.0, 180.0, 270.0, 330.0]),
     "section[2].cable_angles_deg", ["no duplicates"]),
    ("angle-360", _set(["section", 0, "cable_angles_deg"], [0.0, 180.0, 210.0, 270.0, 360.0]),
     "section[0].cable_angles_deg", ["[0, 360)"]),
    ("unordered-fixed", _set(["section", 0, "fixed_angles_deg"], [120.0, 60.0]),
     "section[0].fixed_angles_deg", ["strictly increasing"]),
    ("fixed-on-cable", _set(["section", 0, "cable_angles_deg"], [0.0, 60.0, 210.0, 270.0, 330.0]),
     "section[0].fixed_angles_deg", ["share an angle"]),
    ("fixed-not-neighbours", _set(["section", 0, "fixed_angles_deg"], [60.0, 240.0]),
     "section[0].fixed_angles_deg", ["neighbours"]),
    ("one-fixed-spot", _set(["section", 0, "fixed_angles_deg"], [60.0]),
     "section[0].fixed_angles_deg", ["none or two"]),
    ("three-fixed-spots", _set(["section", 0, "fixed_angles_deg"], [60.0, 90.0, 120.0]),
     "section[0].fixed_angles_deg", ["none or two"]),
    # pulley
    ("pulley-on-shell", _set(["section", 2, "pulley_mm"], [0.0, 36.6]), "section[2].pulley_mm",
     ["inside", "36.600", "radius_mm"]),
    ("pulley-outside", _set(["section", 1, "pulley_mm"], [30.0, 30.0]), "section[1].pulley_mm",
     ["inside", "42.426", "33.420"]),
    ("pulley-one-coordinate", _set(["section", 0, "pulley_mm"], [0.0]), "section[0].pulley_mm", ["[y, z]"]),
    # C_s against the geometry and V_max against the ejected volume
    ("c-s-too-large", _set(["shell", "stretch_coefficient"], 2.0), "shell.stretch_coefficient",
     ["geometric limit", "C_s must be <="]),
    ("v-max-too-small", _set(["shell", "max_water_volume_ml"], 100.0), "shell.max_water_volume_ml",
     ["maximum ejected volume"]),
    # non-numbers
    ("string-number", _set(["hull", "mass_g"], "336"), "hull.mass_g", ["expected a number"]),
    ("bool-number", _set(["crank", "length_mm"], True), "crank.length_mm", ["expected a number"]),
    ("nan-number", _set(["hull", "drag_coefficient"], float("nan")), "hull.drag_coefficient", ["finite"]),
    ("inf-number", _set(["shell", "length_mm"], float("inf")), "shell.length_mm", ["finite"]),
    ("string-in-list", _set(["section", 0, "cable_angles_deg"], [0.0, "north"]),
     "section[0].cable_angles_deg[1]", ["expected a number"]),
    ("string-for-list", _set(["section", 0, "cable_angles_deg"], "0, 180"),
     "section[0].cable_angles_deg", ["list of numbers"]),
    ("number-for-string", _set(["name"], 3), "name", ["string"]),
    ("section-not-table", _set(["section"], [3]), "section[0]", ["table"]),
    ("bad-motor-range", _set(["crank", "motor_range_pps"], [2.0, 1.0]), "crank.motor_range_pps", ["low <= high"]),
]


@pytest.mark.parametrize("edit,key,words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_validation_error_names_the_key(p3_data, edit, key, words):
    data = copy.deepcopy(p3_data)
    edit(data)
    with pytest.raises(ParameterError) as exc:
        prototype_from_mapping(data)
    assert isinstance(exc.value, ValueError)
    assert exc.value.key == key
    message = str(exc.value)
    assert message.startswith(f"{key}: ")
    for word in words:
        assert word in message


def test_c_s_limit_in_message_is_the_geometric_one(p3_data, p3):
    p3_data["shell"]["stretch_coefficient"] = 1.7
    with pytest.raises(ParameterError) as exc:
        prototype_from_mapping(p3_data)
    bound = p3.geometric_limit / (2.0 * p3.crank_length)
    assert f"{bound:.4f}" in str(exc.value)
    # just below the bound is accepted
    p3_data["shell"]["stretch_coefficient"] = 0.999 * bound
    p3_data["shell"]["max_water_volume_ml"] = 1000.0
    assert prototype_from_mapping(p3_data).eps_max < p3.geometric_limit


def test_unmodified_mapping_builds_prototype3(p3_data, p3):
    assert prototype_from_mapping(p3_data) == p3


def test_table_given_as_scalar_says_table_expected(p3_data):
    p3_data["hull"] = 3
    with pytest.raises(ParameterError) as exc:
        prototype_from_mapping(p3_data)
    assert exc.value.key == "hull"
    assert "expected a table" in str(exc.value)


def test_invalid_toml_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text((ASSETS / "prototype3.toml").read_text(encoding="utf-8") + "\n[hull\nmass_g = 3\n",
                   encoding="utf-8")
    with pytest.raises(ParameterError) as exc:
        load_prototype(bad)
    assert exc.value.key == "(file)"
    assert "not valid TOML" in str(exc.value) and "broken.toml" in str(exc.value)


def test_error_in_file_names_the_key(tmp_path):
    text = (ASSETS / "prototype3.toml").read_text(encoding="utf-8").replace("mass_g = 336.0", "mass_g = -336.0")
    path = tmp_path / "neg_mass.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert exc.value.key == "hull.mass_g"


def test_non_mapping_is_refused():
    with pytest.raises(ParameterError) as exc:
        prototype_from_mapping([1, 2, 3])
    assert exc.value.key == "(file)"


# -- one set of bounds, quoted in the key's units (issue 9) --------------------------------------
def _write_edited(tmp_path, old, new, name="edited.toml"):
    text = (ASSETS / "prototype3.toml").read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def test_error_quotes_the_value_in_the_keys_units(tmp_path):
    path = _write_edited(tmp_path, "radius_mm = 32.63", "radius_mm = -32.63")
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert str(exc.value) == "section[0].radius_mm: must lie in (0, 1000] mm, got -32.63 mm"


def test_loader_refuses_an_inflation_coefficient_beyond_the_bound(tmp_path):
    # V_e = 1e12 cm/s^2 would put f_sync at 390517 pps; the loader refuses it as the environments do.
    path = _write_edited(tmp_path, "inflation_coefficient_cm_per_s2 = 10.0",
                         "inflation_coefficient_cm_per_s2 = 1e12")
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert exc.value.key == "shell.inflation_coefficient_cm_per_s2"
    assert "must lie in (0, 10000] cm/s^2, got 1e+12 cm/s^2" in str(exc.value)
    # the largest accepted V_e keeps f_sync below the library's pulse-rate cap
    top = load_prototype("prototype3").replace(v_e=PROTOTYPE_BOUNDS[exc.value.key].high)
    assert top.f_sync < MAX_PULSE_RATE_PPS


def test_loader_refuses_a_pinhole_nozzle(tmp_path):
    path = _write_edited(tmp_path, "nozzle_area_mm2 = 706.9", "nozzle_area_mm2 = 1e-9")
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert exc.value.key == "jet.nozzle_area_mm2"
    assert "must lie in [1, 100000] mm^2, got 1e-09 mm^2" in str(exc.value)


def test_replace_checks_the_same_bounds_in_the_keys_units(p3):
    with pytest.raises(ParameterError) as exc:
        p3.replace(v_e=1e10)  # SI: 1e12 cm/s^2
    assert str(exc.value).endswith("got 1e+12 cm/s^2")
    with pytest.raises(ParameterError) as exc:
        p3.replace(nozzle_area=1e-15)
    assert exc.value.key == "jet.nozzle_area_mm2" and str(exc.value).endswith("got 1e-09 mm^2")


def test_non_utf8_file_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    text = (ASSETS / "prototype3.toml").read_text(encoding="utf-8")
    path.write_bytes(text.replace('description = "', 'description = "Ecoflex \u00e9 ', 1).encode("latin-1"))
    with pytest.raises(ParameterError) as exc:
        load_prototype(path)
    assert exc.value.key == "(file)"
    assert str(path) in str(exc.value) and "not UTF-8" in str(exc.value) and "0xe9" in str(exc.value)


def test_utf8_byte_order_mark_is_accepted(tmp_path, p3):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (ASSETS / "prototype3.toml").read_bytes())
    assert load_prototype(path) == p3


def test_every_numeric_key_has_its_bound_and_the_shipped_files_lie_within(protos):
    from softjet_env.prototypes.schema import _SCHEMA

    numeric = {f"{group}.{key}" for group, keys in _SCHEMA.items() if group not in ("", "paper")
               for key, (_, kind) in keys.items() if kind in ("pos", "nonneg", "frac", "any")}
    assert numeric == set(PROTOTYPE_BOUNDS)
    for p in protos.values():
        for field, key in (("v_e", "shell.inflation_coefficient_cm_per_s2"), ("nozzle_area", "jet.nozzle_area_mm2"),
                           ("c_s", "shell.stretch_coefficient"), ("mass", "hull.mass_g")):
            assert PROTOTYPE_BOUNDS[key].contains(getattr(p, field))


def test_warnings_name_each_departure_from_the_papers_model(protos):
    w = {name: protos[name].warnings() for name in ("prototype1", "prototype2", "prototype3")}
    # P2's calibrated C_s = 1.10 contradicts the meaning of C_s; P1's and P3's (0.65, 0.63) do not.
    assert [s for s in w["prototype2"] if s.startswith("C_s = 1.1")]
    assert not [s for s in w["prototype1"] + w["prototype3"] if s.startswith("C_s")]
    # strokes eps_max / R: P1 52%, P2 83%, P3 50-53%, all beyond the validated 40%
    for name, frac in (("prototype1", "52%"), ("prototype2", "83%"), ("prototype3", "53%")):
        p = protos[name]
        stroke = [s for s in w[name] if s.startswith("the stroke")]
        assert len(stroke) == 1 and frac in stroke[0], (name, stroke)
        assert f"{p.eps_max * 1e3:.1f} mm" in stroke[0]
    # P1's and P2's lobes overlap inside their strokes, P3's do not.
    assert any("lobes overlap" in s for s in w["prototype1"])
    assert any("lobes overlap" in s for s in w["prototype2"])
    assert not any("lobes overlap" in s for s in w["prototype3"])
    # a prototype inside every validated range has no warnings
    q = protos["prototype3"].replace(c_s=0.3 * protos["prototype3"].c_s)
    assert q.warnings() == []
