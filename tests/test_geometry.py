"""Cross-section of the cable-collapsed shell (paper eqs 1-4, docs/MODEL.md section 1).

The expectations are independent of the library: closed forms (full circle, M closed lobes, the
fixed-spot region A_FP), invariances (rotation, scaling) and a reference implementation of eqs 2-4
written here with scipy's brentq (``ref_area``).
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from softjet_env import CrossSection, ParameterError, load_prototype

# Property tests build one or two sections per example; a coarser table (513 nodes instead of
# 4097) keeps them fast. The tabulation accuracy itself is tested on the default tables below.
FAST = {"table_points": 513}
PROPERTY = settings(max_examples=30, deadline=None, derandomize=True)

RIG_RADIUS = 0.025  # paper's test rig: 25 mm internal radius, cables pulled from the centre


def evenly(m: int, rotation_deg: float = 0.0) -> list[float]:
    return [rotation_deg + 360.0 * k / m for k in range(m)]


def rotate(point, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return (c * point[0] - s * point[1], s * point[0] + c * point[1])


# -- an independent implementation of eqs 1-4 (no fixed spots) --------------------------------
def _half_subtended(chord: float, arc: float) -> float:
    """beta of eq 2, (m / 2a) beta - sin(beta / 2) = 0, non-trivial root in (0, 2 pi]."""
    if chord <= 0.0:
        return 2.0 * math.pi
    k = chord / (2.0 * arc)
    return brentq(lambda b: k * b - math.sin(0.5 * b), 1e-9, 2.0 * math.pi, xtol=1e-15, rtol=1e-15)


def _segment(chord: float, arc: float) -> float:
    if chord >= arc:
        return 0.0  # taut arc
    beta = _half_subtended(chord, arc)
    r = arc / beta
    return 0.5 * r * r * (beta - math.sin(beta))  # circular segment, valid for beta > pi too


def ref_area(radius, cable_angles_deg, pulley, eps) -> float:
    """Water area at contraction eps: shoelace of the displaced vertices + arc segments."""
    gam = np.deg2rad(np.sort(np.asarray(cable_angles_deg, float) % 360.0))
    base = radius * np.stack([np.cos(gam), np.sin(gam)], axis=1)
    o = np.asarray(pulley, float)
    to_o = o - base
    pts = base + eps * to_o / np.linalg.norm(to_o, axis=1)[:, None]
    y, z = pts[:, 0], pts[:, 1]
    poly = 0.5 * float(np.sum(y * np.roll(z, -1) - np.roll(y, -1) * z))
    m = len(gam)
    total = poly
    for k in range(m):
        dg = (gam[(k + 1) % m] - gam[k]) % (2.0 * math.pi) if m > 1 else 2.0 * math.pi
        chord = float(np.linalg.norm(pts[(k + 1) % m] - pts[k]))
        total += _segment(chord, radius * dg)
    return total


def fixed_region_area(radius, fixed_deg, pulley) -> float:
    """A_FP: region between the fixed spots' arc (counter-clockwise) and the pulley O."""
    g1, g2 = np.deg2rad(fixed_deg)
    theta = (g2 - g1) % (2.0 * math.pi)
    f1 = radius * np.array([math.cos(g1), math.sin(g1)])
    f2 = radius * np.array([math.cos(g2), math.sin(g2)])
    o = np.asarray(pulley, float)
    d1, d2 = f2 - f1, o - f1
    triangle = 0.5 * (d1[0] * d2[1] - d1[1] * d2[0])  # signed: F1 -> F2 -> O
    return 0.5 * radius**2 * (theta - math.sin(theta)) + triangle


def shoelace(points: np.ndarray) -> float:
    y, z = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(y * np.roll(z, -1) - np.roll(y, -1) * z))


@functools.lru_cache(maxsize=1)
def prototype_sections():
    out = []
    for name in ("prototype1", "prototype2", "prototype3"):
        p = load_prototype(name)
        out += [(f"{name}[{i}]", cs) for i, cs in enumerate(p.cross_sections)]
    return tuple(out)


# A section limited by a taut arc, not by the pulley: P3's layout with the pulley below the
# centre, so the cable at 0 deg moves away from the fixed spot at 60 deg.
TAUT = ("taut", CrossSection(0.03, [0.0, 180.0, 210.0, 270.0, 330.0], [60.0, 120.0], (0.0, -0.015)))
RIG = [(f"rig{m}", CrossSection(RIG_RADIUS, evenly(m))) for m in (4, 5, 8, 10)]
SECTIONS = [*prototype_sections(), *RIG, TAUT]
WITH_FIXED_SPOTS = [(n, cs) for n, cs in SECTIONS if cs.fixed_angles_deg]


radii = st.floats(1e-3, 0.2)
rotations = st.floats(0.0, 360.0)
fractions = st.floats(0.0, 1.0)


# -- unstrained area ------------------------------------------------------------------------
@PROPERTY
@given(m=st.integers(1, 12), radius=radii, rotation=rotations)
def test_unstrained_area_is_full_circle(m, radius, rotation):
    cs = CrossSection(radius, evenly(m, rotation), **FAST)
    full = math.pi * radius**2
    assert cs.area(0.0) == pytest.approx(full, rel=1e-9)
    assert cs.direct_area(0.0) == pytest.approx(full, rel=1e-9)
    assert cs.area_unstrained == pytest.approx(full, rel=1e-9)


@pytest.mark.parametrize("name,cs", WITH_FIXED_SPOTS, ids=[n for n, _ in WITH_FIXED_SPOTS])
def test_fixed_spots_remove_the_solid_region(name, cs):
    expected = math.pi * cs.radius**2 - fixed_region_area(cs.radius, cs.fixed_angles_deg, cs.pulley)
    assert cs.area_unstrained == pytest.approx(expected, rel=1e-9)
    assert cs.area(0.0) == pytest.approx(expected, rel=1e-9)


def test_fixed_spot_region_is_one_sixth_with_pulley_at_centre():
    r = 0.03
    cs = CrossSection(r, [0.0, 180.0, 210.0, 270.0, 330.0], [60.0, 120.0], (0.0, 0.0))
    assert cs.area(0.0) == pytest.approx(math.pi * r * r * 5.0 / 6.0, rel=1e-9)


# -- monotonicity and bounds ----------------------------------------------------------------
def _check_monotone_bounded(cs):
    full = math.pi * cs.radius**2
    eps = np.linspace(0.0, cs.max_contraction, 400)
    for values in (cs.area(eps), cs.direct_area(eps)):
        assert np.all(np.isfinite(values))
        assert np.all(values >= -1e-12 * full)
        assert np.all(values <= full * (1 + 1e-12))
        assert np.all(np.diff(values) <= 1e-12 * full), "area must not grow as the cables shorten"
    assert cs.area(cs.max_contraction) < cs.area(0.0)


@PROPERTY
@given(m=st.integers(2, 12), radius=radii, rotation=rotations)
def test_area_decreases_with_contraction_pulley_at_centre(m, radius, rotation):
    _check_monotone_bounded(CrossSection(radius, evenly(m, rotation), **FAST))


@PROPERTY
@given(m=st.integers(2, 12), radius=radii, rotation=rotations,
       r_frac=st.floats(0.0, 0.49), direction=st.floats(0.0, 2 * math.pi))
def test_area_decreases_with_contraction_off_centre_pulley(m, radius, rotation, r_frac, direction):
    # Off-centre pulleys |O| < 0.5 R keep the area monotone as well (checked on 400 random
    # geometries while writing this test), so the full monotonicity check applies here too.
    pulley = (r_frac * radius * math.cos(direction), r_frac * radius * math.sin(direction))
    _check_monotone_bounded(CrossSection(radius, evenly(m, rotation), pulley=pulley, **FAST))


# -- invariances ----------------------------------------------------------------------------
@PROPERTY
@given(m=st.integers(1, 8), radius=st.floats(5e-3, 0.1), k=st.floats(0.05, 20.0),
       r_frac=st.floats(0.0, 0.8), direction=st.floats(0.0, 2 * math.pi),
       rotation=rotations, frac=fractions)
def test_area_scales_with_length_squared(m, radius, k, r_frac, direction, rotation, frac):
    pulley = (r_frac * radius * math.cos(direction), r_frac * radius * math.sin(direction))
    a = CrossSection(radius, evenly(m, rotation), pulley=pulley, **FAST)
    b = CrossSection(k * radius, evenly(m, rotation), pulley=(k * pulley[0], k * pulley[1]), **FAST)
    assert b.max_contraction == pytest.approx(k * a.max_contraction, rel=1e-9)
    eps = frac * a.max_contraction
    assert b.area(k * eps) == pytest.approx(k * k * a.area(eps), rel=1e-6, abs=1e-12 * k * k * radius**2)
    assert b.direct_area(k * eps) == pytest.approx(k * k * a.direct_area(eps), rel=1e-6,
                                                   abs=1e-12 * k * k * radius**2)


@PROPERTY
@given(m=st.integers(1, 9), radius=st.floats(5e-3, 0.1), phi=st.floats(-720.0, 720.0),
       r_frac=st.floats(0.0, 0.8), direction=st.floats(0.0, 2 * math.pi), frac=fractions)
def test_area_invariant_under_rotation(m, radius, phi, r_frac, direction, frac):
    angles = evenly(m, 7.0)
    pulley = (r_frac * radius * math.cos(direction), r_frac * radius * math.sin(direction))
    a = CrossSection(radius, angles, pulley=pulley, **FAST)
    b = CrossSection(radius, [g + phi for g in angles], pulley=rotate(pulley, phi), **FAST)
    assert b.max_contraction == pytest.approx(a.max_contraction, rel=1e-9)
    eps = frac * a.max_contraction
    assert b.area(eps) == pytest.approx(a.area(eps), rel=1e-6, abs=1e-12 * radius**2)
    assert b.direct_area(eps) == pytest.approx(a.direct_area(eps), rel=1e-6, abs=1e-12 * radius**2)


@PROPERTY
@given(radius=st.floats(5e-3, 0.1), phi=st.floats(-720.0, 720.0), z_frac=st.floats(-0.6, 0.95),
       frac=fractions)
def test_area_invariant_under_rotation_with_fixed_spots(radius, phi, z_frac, frac):
    cables, fixed = [0.0, 180.0, 210.0, 270.0, 330.0], [60.0, 120.0]
    pulley = (0.0, z_frac * radius)
    a = CrossSection(radius, cables, fixed, pulley, **FAST)
    b = CrossSection(radius, [g + phi for g in cables], [g + phi for g in fixed], rotate(pulley, phi),
                     **FAST)
    assert b.limit_kind == a.limit_kind
    assert b.max_contraction == pytest.approx(a.max_contraction, rel=1e-9)
    eps = frac * a.max_contraction
    assert b.area(eps) == pytest.approx(a.area(eps), rel=1e-6, abs=1e-12 * radius**2)
    assert b.area_unstrained == pytest.approx(a.area_unstrained, rel=1e-9)


# -- the table against the direct solve ------------------------------------------------------
@pytest.mark.parametrize("name,cs", SECTIONS, ids=[n for n, _ in SECTIONS])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(fracs=st.lists(fractions, min_size=1, max_size=20))
def test_tabulated_area_matches_direct_solve(name, cs, fracs):
    eps = np.asarray(fracs) * cs.max_contraction
    assert np.allclose(cs.area(eps), cs.direct_area(eps), rtol=1e-6, atol=0.0)


@pytest.mark.parametrize("name,cs", SECTIONS, ids=[n for n, _ in SECTIONS])
def test_area_slope_matches_finite_difference(name, cs):
    rng = np.random.default_rng(12345)
    # Stay off the last 2%: at a taut limit the true slope is unbounded.
    eps = rng.uniform(0.0, 0.98, 60) * cs.max_contraction
    eps = np.concatenate([eps, [0.0 + 1e-6 * cs.max_contraction]])
    h = 1e-7 * cs.radius
    fd = (cs.direct_area(eps + h) - cs.direct_area(eps - h)) / (2.0 * h)
    slope = cs.darea_deps(eps)
    assert np.all(slope <= 1e-9 * cs.radius)  # the area falls as the cables shorten
    # Near eps = 0 the slope is small and falls linearly to 0 (the cubic table resolves it to ~1e-6 of the
    # typical slope: ~2e-6 for the 10-cable rig), hence the absolute part of the tolerance.
    np.testing.assert_allclose(slope, fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))


def test_tabulated_area_matches_reference_implementation():
    rng = np.random.default_rng(7)
    for _ in range(12):
        m = int(rng.integers(1, 7))
        radius = float(rng.uniform(0.01, 0.05))
        angles = np.sort(rng.choice(np.arange(0.0, 360.0, 10.0), m, replace=False))
        r, th = rng.uniform(0, 0.8) * radius, rng.uniform(0, 2 * math.pi)
        pulley = (r * math.cos(th), r * math.sin(th))
        cs = CrossSection(radius, angles, pulley=pulley)
        for frac in rng.uniform(0.0, 1.0, 5):
            eps = frac * cs.max_contraction
            expected = ref_area(radius, angles, pulley, eps)
            assert cs.direct_area(eps) == pytest.approx(expected, rel=1e-9, abs=1e-14)
            assert cs.area(eps) == pytest.approx(expected, rel=1e-6)


# -- closed forms ----------------------------------------------------------------------------
@pytest.mark.parametrize("m", range(1, 13))
@pytest.mark.parametrize("radius", [RIG_RADIUS, 0.3])
def test_all_cables_at_centre_leave_m_closed_lobes(m, radius):
    # At eps = R every cable point sits at the centre; each lobe is a full circle of circumference
    # 2 pi R / M, area (2 pi R / M)^2 / (4 pi), and the M lobes hold pi R^2 / M.
    cs = CrossSection(radius, evenly(m, 13.0))
    assert cs.limit_kind == "pulley"
    assert cs.max_contraction == pytest.approx(radius, rel=1e-12)
    expected = math.pi * radius**2 / m
    assert cs.area(radius) == pytest.approx(expected, rel=1e-9)
    assert cs.direct_area(radius) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("angles", [(0.0, 180.0), (0.0, 90.0), (30.0, 250.0)])
@pytest.mark.parametrize("eps_frac", [1e-4, 0.01, 0.05, 0.1])
def test_two_cables_by_hand(angles, eps_frac):
    # Two cable points pulled toward the centre: the polygon of two vertices has no area, so the
    # water is the two circular segments on the chord between the displaced points.
    radius = 0.02
    eps = eps_frac * radius
    g1, g2 = np.deg2rad(angles)
    p1 = (radius - eps) * np.array([math.cos(g1), math.sin(g1)])
    p2 = (radius - eps) * np.array([math.cos(g2), math.sin(g2)])
    chord = float(np.hypot(*(p2 - p1)))
    total = 0.0
    for arc in (radius * (g2 - g1), radius * (2 * math.pi - (g2 - g1))):
        beta = brentq(lambda b, a=arc: chord / (2 * a) * b - math.sin(b / 2), 1e-6, 2 * math.pi)
        r = arc / beta
        total += r * arc / 2 - r * math.cos(beta / 2) * chord / 2  # eq 3 as printed
    cs = CrossSection(radius, angles)
    assert cs.area(eps) == pytest.approx(total, rel=1e-8)
    assert cs.direct_area(eps) == pytest.approx(total, rel=1e-10)
    # and it is below the unstrained circle by a first-order amount
    assert 0.0 < math.pi * radius**2 - total < 4 * math.pi * radius * eps


def test_rig_more_cables_collapse_more_but_not_proportionally():
    shortening = 0.010  # 10 mm of the 25 mm radius (the model holds to ~40% of R)
    full = math.pi * RIG_RADIUS**2
    counts = [4, 5, 8, 10]
    drops = {m: full - float(cs.area(shortening)) for (_, cs), m in zip(RIG, counts, strict=True)}
    for m1, m2 in itertools.pairwise(counts):
        assert drops[m2] > drops[m1], "more cables give less area at the same shortening"
        assert drops[m2] / drops[m1] < m2 / m1, "but the drop grows less than the cable count"
    # Independent numbers from the reference implementation.
    for m in counts:
        assert drops[m] == pytest.approx(full - ref_area(RIG_RADIUS, evenly(m), (0, 0), shortening), rel=1e-7)


# -- limits and bad input -----------------------------------------------------------------------
@pytest.mark.parametrize("name,cs", [RIG[0], TAUT, prototype_sections()[0]], ids=["rig4", "taut", "p1"])
def test_contraction_beyond_limit_is_clamped_or_refused(name, cs):
    top = cs.max_contraction
    at_limit = float(cs.area(top))
    assert math.isfinite(at_limit)
    for beyond in (top * 1.000001, top * 1.5, 10 * cs.radius):
        assert float(cs.area(beyond)) == at_limit
        assert math.isfinite(float(cs.direct_area(beyond)))
        assert math.isfinite(float(cs.darea_deps(beyond)))
    assert float(cs.area(-0.1 * top)) == float(cs.area(0.0))
    for bad in (top * 1.01, -1e-6, [0.0, top * 2]):
        with pytest.raises(ParameterError) as exc:
            cs.area(bad, clip=False)
        assert exc.value.key == "eps"
        assert "[0, " in str(exc.value) and cs.limit_kind in str(exc.value)
        with pytest.raises(ParameterError) as exc:
            cs.darea_deps(bad, clip=False)
        assert exc.value.key == "eps"
    assert float(cs.area(top, clip=False)) == at_limit


def test_taut_limit_is_where_an_arc_is_straight():
    _, cs = TAUT
    assert cs.limit_kind == "taut"
    pts = cs.displaced_vertices(cs.max_contraction)
    # The arc from the cable at 0 deg to the fixed spot at 60 deg (length R pi / 3) is straight.
    r = cs.radius
    cable0 = pts[np.argmin(np.linalg.norm(cs.displaced_vertices(0.0) - [r, 0.0], axis=1))]
    fixed60 = r * np.array([0.5, math.sqrt(3) / 2])
    assert np.hypot(*(fixed60 - cable0)) == pytest.approx(r * math.pi / 3, rel=1e-9)
    assert cs.max_contraction < np.hypot(r, 0.015)  # reached before the cable meets the pulley


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), [0.001, float("nan")]])
def test_non_finite_contraction_raises(bad):
    cs = RIG[0][1]
    for fn in (cs.area, cs.darea_deps):
        with pytest.raises(ParameterError) as exc:
            fn(bad)
        assert exc.value.key == "eps"
        assert "finite" in str(exc.value)


@pytest.mark.parametrize(
    "kwargs,key,words",
    [
        (dict(radius=0.0, cable_angles_deg=[0, 90]), "radius", "> 0"),
        (dict(radius=-0.02, cable_angles_deg=[0, 90]), "radius", "> 0"),
        (dict(radius=float("nan"), cable_angles_deg=[0, 90]), "radius", "> 0"),
        (dict(radius="wide", cable_angles_deg=[0, 90]), "radius", "metres"),
        (dict(radius=0.02, cable_angles_deg=[0, 90], pulley=(0.02, 0.0)), "pulley", "strictly inside"),
        (dict(radius=0.02, cable_angles_deg=[0, 90], pulley=(0.015, 0.015)), "pulley", "radius = 0.02"),
        (dict(radius=0.02, cable_angles_deg=[0, 90], pulley=(0.0,)), "pulley", "two finite"),
        (dict(radius=0.02, cable_angles_deg=[0, 90, 90]), "cable_angles_deg", "distinct"),
        (dict(radius=0.02, cable_angles_deg=[0, 360]), "cable_angles_deg", "distinct modulo 360"),
        (dict(radius=0.02, cable_angles_deg=[0, 60], fixed_angles_deg=[60, 120]), "cable_angles_deg",
         "distinct"),
        (dict(radius=0.02, cable_angles_deg=[]), "cable_angles_deg", "at least one"),
        (dict(radius=0.02, cable_angles_deg=[0, float("nan")]), "cable_angles_deg", "finite"),
        (dict(radius=0.02, cable_angles_deg=[0, 180], fixed_angles_deg=[60, 240]), "fixed_angles_deg",
         "neighbours"),
        (dict(radius=0.02, cable_angles_deg=[0, 180], fixed_angles_deg=[60]), "fixed_angles_deg",
         "none or two"),
        (dict(radius=0.02, cable_angles_deg=[0, 180], fixed_angles_deg=[60, 90, 120]),
         "fixed_angles_deg", "none or two"),
    ],
)
def test_invalid_section_names_the_parameter(kwargs, key, words):
    with pytest.raises(ParameterError) as exc:
        CrossSection(**kwargs)
    assert isinstance(exc.value, ValueError)
    assert exc.value.key == key
    assert str(exc.value).startswith(f"{key}: ")
    assert words in str(exc.value)


# -- outline -----------------------------------------------------------------------------------
@pytest.mark.parametrize("m", [2, 5, 8])
@pytest.mark.parametrize("frac", [0.0, 0.3, 0.8])
def test_outline_encloses_the_area(m, frac):
    cs = CrossSection(RIG_RADIUS, evenly(m), pulley=(0.002, -0.001))
    eps = frac * cs.max_contraction
    o = cs.outline(eps, points_per_arc=2000)
    assert o.ndim == 2 and o.shape[1] == 2
    assert np.array_equal(o[0], o[-1])  # closed
    assert shoelace(o[:-1]) == pytest.approx(float(cs.area(eps)), rel=1e-5)
    # the unstrained outline is the circle itself
    if frac == 0.0:
        np.testing.assert_allclose(np.hypot(o[:, 0], o[:, 1]), RIG_RADIUS, rtol=1e-9)


def test_outline_of_closed_lobes():
    r = RIG_RADIUS
    one = CrossSection(r, [0.0])
    for eps in (0.0, 0.4 * r):
        # one cable: the whole shell is a closed lobe of circumference 2 pi R through the displaced
        # point (R - eps, 0), bulging away from the pulley, i.e. centred at (-eps, 0)
        o = one.outline(eps, points_per_arc=200)
        np.testing.assert_allclose(np.hypot(o[:, 0] + eps, o[:, 1]), r, rtol=1e-9)
    four = CrossSection(r, evenly(4))
    o = four.outline(r, points_per_arc=200)
    # four lobes of radius R/4 through the centre, bulging toward 45, 135, 225, 315 deg
    assert np.max(np.hypot(o[:, 0], o[:, 1])) == pytest.approx(r / 2, rel=1e-3)


def test_outline_passes_through_both_fixed_spots():
    cs = load_prototype("prototype3").cross_sections[0]
    o = cs.outline(0.0, points_per_arc=16)
    for g in cs.fixed_angles_deg:
        spot = cs.radius * np.array([math.cos(math.radians(g)), math.sin(math.radians(g))])
        assert np.min(np.linalg.norm(o - spot, axis=1)) < 1e-12
    assert np.min(np.linalg.norm(o - cs.pulley, axis=1)) < 1e-12
    # With the vertex present the polygon error falls like 1/n^2, not 1/n.
    o = cs.outline(0.0, points_per_arc=1000)
    assert shoelace(o[:-1]) == pytest.approx(float(cs.area(0.0)), rel=1e-6)


@pytest.mark.parametrize("name,lo,hi", [("prototype1", 13.5, 14.6), ("prototype2", 26.0, 27.9)])
def test_lobes_of_p1_and_p2_overlap_inside_their_strokes(name, lo, hi):
    p = load_prototype(name)
    cs = p.cross_sections[0]
    onset = cs.self_intersection_eps
    # the audit found 14.6 and 27.8 mm on coarse polylines; finer arcs overlap a little earlier
    assert lo * 1e-3 < onset < hi * 1e-3 < p.eps_max
    assert not cs.self_intersects(0.97 * onset, 256) and cs.self_intersects(1.03 * onset, 256)
    assert not cs.self_intersects(0.0) and cs.self_intersects(p.eps_max)
    # Where they overlap, the outline's signed area (each lobe counted with its winding) exceeds
    # the area of the region it covers, which a fine raster measures independently.
    eps = p.eps_max
    path = cs.outline(eps, 256)
    y, z = path[:, 0], path[:, 1]
    shoelace = 0.5 * abs(np.sum(y[:-1] * z[1:] - y[1:] * z[:-1]))
    from matplotlib.path import Path as MplPath
    g = np.linspace(-cs.radius * 1.3, cs.radius * 1.3, 700)
    yy, zz = np.meshgrid(g, g)
    inside = MplPath(path).contains_points(np.column_stack([yy.ravel(), zz.ravel()]), radius=0.0)
    covered = inside.sum() * (g[1] - g[0]) ** 2
    assert shoelace > covered * (1 + 1e-3)
    assert shoelace == pytest.approx(cs.area(eps), rel=2e-3)


def test_p3_lobes_do_not_overlap_inside_its_stroke():
    p = load_prototype("prototype3")
    for cs in p.cross_sections:
        onset = cs.self_intersection_eps
        assert onset is None or onset > p.eps_max
        assert not cs.self_intersects(p.eps_max)
