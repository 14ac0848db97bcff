"""Cross-section of the elastic shell collapsed by cables (paper eqs 1-4).

Frame: the section lies in the paper's yz-plane with its centre C at the origin; a point is stored
as (y, z) in metres and angles are measured in degrees from +y, counter-clockwise (docs/MODEL.md, section 1).
Each cable attachment point moves by the contraction ``eps`` straight toward the fixed pulley O;
fixed spots never move. Every deformable arc between neighbouring vertices keeps its length and is
redrawn as a circular arc through its displaced end points (eqs 1-3). The water area is the
shoelace area of the displaced vertices, with O inserted between two fixed spots, plus the circular
segments of the deformable arcs (eq 4). The region between the fixed spots' arc and O holds solid
parts and no water (the term A_FP of eq 4).

Eqs 2-3 are solved only when a ``CrossSection`` is built; ``area`` and ``darea_deps`` then read a
cubic table (``direct_area`` keeps the direct solve for checks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq

from ..errors import ParameterError
from .lookup_tables import UniformCubic

_TWO_PI = 2.0 * math.pi


def solve_half_angle(k: np.ndarray) -> np.ndarray:
    """Half the subtended angle, x = beta / 2, of an arc whose chord/arc ratio is ``k`` (eq 2).

    Eq 2, (m / 2a) beta - sin(beta / 2) = 0, reads sin(x) / x = k with x in (0, pi); k = 1 is a
    taut (flat) arc, x = 0, and k = 0 a closed circle, x = pi. Vectorized Newton from an upper bound:
    f(x) = sin x - k x is concave on (0, pi), so iterates from the right converge monotonically.
    """
    k = np.clip(np.asarray(k, dtype=float), 0.0, 1.0)
    one_minus_k = 1.0 - k
    # Upper bound on the root from sin(x)/x <= 1 - x^2/6 + x^4/120 (valid where 1 - k <= 5/6).
    disc = np.maximum(100.0 - 120.0 * np.minimum(one_minus_k, 5.0 / 6.0), 0.0)
    x = np.where(one_minus_k <= 5.0 / 6.0, np.sqrt(np.maximum(10.0 - np.sqrt(disc), 0.0)), math.pi)
    x = np.minimum(x, math.pi)
    for _ in range(60):
        f = np.sin(x) - k * x
        fp = np.cos(x) - k
        # fp < 0 right of the root; guard the flat limit where both vanish.
        step = np.where(fp < -1e-300, f / np.where(fp < -1e-300, fp, -1.0), 0.0)
        x_new = np.maximum(x - step, 0.0)
        if np.all(np.abs(x_new - x) <= 1e-15 * np.maximum(x, 1e-300)):
            x = x_new
            break
        x = x_new
    return x


def segment_area(arc: np.ndarray, chord: np.ndarray) -> np.ndarray:
    """Area (m^2) between a circular arc of length ``arc`` and its chord ``chord`` (eqs 1-3).

    Valid for a subtended angle beta beyond pi too; a taut arc (chord >= arc) has zero area.
    """
    arc = np.asarray(arc, dtype=float)
    chord = np.asarray(chord, dtype=float)
    k = np.divide(chord, arc, out=np.ones(np.broadcast(arc, chord).shape), where=arc > 0)
    x = solve_half_angle(k)
    beta = 2.0 * x
    safe_beta = np.where(beta > 0, beta, 1.0)
    r = arc / safe_beta
    area = 0.5 * r * arc - r * np.cos(x) * 0.5 * chord
    return np.where(beta > 0, np.maximum(area, 0.0), 0.0)


def _shoelace(points: np.ndarray) -> np.ndarray:
    """Signed area of polygons ``points[..., n, 2]`` (counter-clockwise positive)."""
    y = points[..., 0]
    z = points[..., 1]
    return 0.5 * np.sum(y * np.roll(z, -1, axis=-1) - np.roll(y, -1, axis=-1) * z, axis=-1)


def _as_angles(name: str, values: Sequence[float]) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a list of angles in degrees, got {values!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, "angles must be finite numbers of degrees")
    return arr


#: How eq 4 treats overlapping lobes (``CrossSection(lobes=...)``): counted twice (the paper's
#: sum, the default) or once (the union).
LOBE_RULES = ("sum", "union")


class CrossSection:
    """One cable-collapsed cross-section of the shell (eqs 1-4), in SI units.

    Parameters
    ----------
    radius:
        Unstrained radius R_N of the section (m), > 0.
    cable_angles_deg:
        Angles gamma of the cable attachment points (degrees from +y, counter-clockwise), at least
        one, distinct modulo 360.
    fixed_angles_deg:
        Angles of the fixed spots that never move: none, or two neighbouring ones (no cable on the
        arc between them, which holds solid parts). Prototype-3 has 60 and 120.
    pulley:
        Position (y, z) of the fixed pulley O in metres, strictly inside the section (|O| < R).
    table_points:
        Size of the tabulation of A(eps) built once here.
    lobes:
        ``"sum"`` (default, eq 4 as printed: overlapping lobes counted twice) or ``"union"`` (the
        overlap, :meth:`lobe_overlap_area`, subtracted: each point of water counted once). The
        overlap is tabulated on 257 nodes and interpolated (about 1 s more to build when lobes
        overlap). docs/MODEL.md section 1.
    """

    def __init__(
        self,
        radius: float,
        cable_angles_deg: Sequence[float],
        fixed_angles_deg: Sequence[float] = (),
        pulley: Sequence[float] = (0.0, 0.0),
        *,
        table_points: int = 4097,
        lobes: str = "sum",
    ):
        try:
            radius = float(radius)
        except (TypeError, ValueError):
            raise ParameterError("radius", f"expected a length in metres, got {radius!r}") from None
        if not (math.isfinite(radius) and radius > 0.0):
            raise ParameterError("radius", f"must be a finite length > 0 m, got {radius!r}")
        if lobes not in LOBE_RULES:
            raise ParameterError("lobes", f"must be one of {', '.join(map(repr, LOBE_RULES))}, got {lobes!r}")
        self.lobes = lobes
        cables = _as_angles("cable_angles_deg", cable_angles_deg)
        fixed = _as_angles("fixed_angles_deg", fixed_angles_deg)
        if cables.size < 1:
            raise ParameterError("cable_angles_deg", "at least one cable attachment is needed")
        if fixed.size not in (0, 2):
            raise ParameterError(
                "fixed_angles_deg", f"expected none or two fixed spots, got {fixed.size}"
            )
        try:
            pulley_arr = np.asarray(pulley, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ParameterError("pulley", f"expected (y, z) in metres, got {pulley!r}") from None
        if pulley_arr.size != 2 or not np.all(np.isfinite(pulley_arr)):
            raise ParameterError("pulley", f"expected two finite coordinates (y, z) in m, got {pulley!r}")
        if math.hypot(*pulley_arr) >= radius:
            raise ParameterError(
                "pulley",
                f"must lie strictly inside the section (distance from centre < radius = {radius:g} m),"
                f" got ({pulley_arr[0]:g}, {pulley_arr[1]:g}) at distance {math.hypot(*pulley_arr):g} m",
            )

        angles = np.concatenate([cables, fixed]) % 360.0
        is_cable = np.concatenate([np.ones(cables.size, bool), np.zeros(fixed.size, bool)])
        order = np.argsort(angles, kind="stable")
        angles = angles[order]
        is_cable = is_cable[order]
        gaps = np.diff(np.concatenate([angles, angles[:1] + 360.0]))
        if angles.size > 1 and np.min(gaps) < 1e-9:
            raise ParameterError(
                "cable_angles_deg", "attachment and fixed-spot angles must be distinct modulo 360"
            )

        self.radius = radius
        self.pulley = pulley_arr
        self.cable_angles_deg = tuple(float(a) for a in np.sort(cables % 360.0))
        self.fixed_angles_deg = tuple(float(a) for a in np.sort(fixed % 360.0))

        n = angles.size
        if fixed.size == 2:
            # The solid arc runs counter-clockwise from one fixed spot to the next vertex, which
            # must be the other fixed spot.
            starts = [i for i in range(n) if not is_cable[i] and not is_cable[(i + 1) % n]]
            if not starts:
                raise ParameterError(
                    "fixed_angles_deg",
                    "the two fixed spots must be neighbours: no cable attachment may lie on the"
                    " solid arc between them",
                )
            j = starts[0]
            # Walk the water boundary from the far fixed spot round to the near one, then O.
            idx = [(j + 1 + s) % n for s in range(n)]
            self._solid_arc = (angles[j], angles[(j + 1) % n] + (360.0 if j == n - 1 else 0.0))
        else:
            idx = list(range(n))
            self._solid_arc = None
        gam = np.deg2rad(angles[idx])
        self._vertex_angles = gam
        base = radius * np.stack([np.cos(gam), np.sin(gam)], axis=1)
        cable_mask = is_cable[idx]
        to_pulley = pulley_arr[None, :] - base
        dist = np.linalg.norm(to_pulley, axis=1)
        directions = np.where(cable_mask[:, None], to_pulley / dist[:, None], 0.0)
        self._base = base
        self._dirs = directions
        self._has_pulley_vertex = fixed.size == 2
        if self._has_pulley_vertex:
            n_arcs = n - 1
        else:
            n_arcs = n
        self._arc_i0 = np.arange(n_arcs)
        self._arc_i1 = (np.arange(n_arcs) + 1) % n
        dgam = (gam[self._arc_i1] - gam[self._arc_i0]) % _TWO_PI
        if n == 1:
            dgam = np.array([_TWO_PI])
        self._arc_len = radius * dgam

        # Geometric limit: a cable point reaches the pulley, or a lobe arc is pulled taut.
        eps_pulley = float(np.min(dist[cable_mask]))
        self._limit_kind = "pulley"
        eps_limit = eps_pulley
        probe = np.linspace(0.0, eps_pulley, 2001)
        ratio = self._max_chord_ratio(probe)
        over = np.nonzero(ratio >= 1.0)[0]
        if over.size:
            i = int(over[0])
            eps_limit = brentq(
                lambda e: float(self._max_chord_ratio(np.array([e]))[0]) - 1.0,
                probe[i - 1],
                probe[i],
                xtol=1e-15,
            )
            self._limit_kind = "taut"
        self.max_contraction = float(eps_limit)
        self.area_unstrained = float(self.direct_area(0.0))

        # Tabulate once. Near a taut limit A(eps) has a square-root end, so tabulate in
        # s with eps = e_max (1 - (1 - s)^2), where A is smooth.
        s = np.linspace(0.0, 1.0, int(table_points))
        eps_nodes = self._eps_of_s(s)
        values = self.direct_area(eps_nodes)
        if lobes == "union" and self.self_intersection_eps is not None:
            # The overlap is 0 up to its onset; tabulate it past there on 129 nodes (64-point arcs:
            # within 1e-4 of the area, tested) and interpolate to the table's nodes.
            coarse = self._eps_of_s(np.linspace(0.0, 1.0, 129))
            start = 0.98 * self.self_intersection_eps
            overlap = np.array([self.lobe_overlap_area(e, 64) if e >= start else 0.0 for e in coarse])
            values = values - np.maximum(UniformCubic(0.0, 1.0, overlap)(s), 0.0) * (eps_nodes >= start)
        self._table = UniformCubic(0.0, 1.0, values)

    # -- tabulation coordinate -------------------------------------------------------------
    def _eps_of_s(self, s):
        if self._limit_kind == "taut":
            return self.max_contraction * (1.0 - (1.0 - s) ** 2)
        return self.max_contraction * s

    def _s_of_eps(self, eps):
        e = np.clip(eps, 0.0, self.max_contraction) / self.max_contraction
        if self._limit_kind == "taut":
            return 1.0 - np.sqrt(np.maximum(1.0 - e, 0.0))
        return e

    def _deps_ds(self, s):
        if self._limit_kind == "taut":
            # Kept finite at the taut end, where the true slope is unbounded.
            return 2.0 * self.max_contraction * np.maximum(1.0 - s, 1e-6)
        return np.full_like(s, self.max_contraction)

    # -- direct solve (eqs 1-4) --------------------------------------------------------------
    def displaced_vertices(self, eps) -> np.ndarray:
        """Vertices A'_NK at contraction ``eps`` (m), shape eps.shape + (K, 2), in boundary order."""
        eps = np.asarray(eps, dtype=float)
        return self._base + eps[..., None, None] * self._dirs

    def _max_chord_ratio(self, eps: np.ndarray) -> np.ndarray:
        pts = self.displaced_vertices(eps)
        chord = np.linalg.norm(pts[..., self._arc_i1, :] - pts[..., self._arc_i0, :], axis=-1)
        return np.max(chord / self._arc_len, axis=-1)

    def direct_area(self, eps) -> np.ndarray:
        """Water area (m^2) at contraction ``eps`` by solving eqs 2-4 directly (slow; for checks).

        ``eps`` is clamped to [0, max_contraction].
        """
        eps = np.clip(np.asarray(eps, dtype=float), 0.0, getattr(self, "max_contraction", np.inf))
        pts = self.displaced_vertices(eps)
        chord = np.linalg.norm(pts[..., self._arc_i1, :] - pts[..., self._arc_i0, :], axis=-1)
        segments = np.sum(segment_area(self._arc_len, chord), axis=-1)
        if self._has_pulley_vertex:
            pulley = np.broadcast_to(self.pulley, pts.shape[:-2] + (1, 2))
            pts = np.concatenate([pts, pulley], axis=-2)
        return _shoelace(pts) + segments

    # -- fast public API -----------------------------------------------------------------------
    def _check(self, eps, clip: bool) -> np.ndarray:
        eps = np.asarray(eps, dtype=float)
        if not np.all(np.isfinite(eps)):
            raise ParameterError("eps", "contraction must be finite")
        if not clip and (np.any(eps < 0.0) or np.any(eps > self.max_contraction)):
            raise ParameterError(
                "eps",
                f"contraction must lie in [0, {self.max_contraction:.6g}] m (the geometric limit"
                f" of this section: {self._limit_kind}); got {eps.min():.6g}..{eps.max():.6g} m",
            )
        return eps

    def area(self, eps, *, clip: bool = True):
        """Water area A_N (m^2) at contraction ``eps`` (m), eq 4, vectorized.

        Contractions outside [0, max_contraction] are clamped (``clip=True``) or refused.
        """
        eps = self._check(eps, clip)
        return self._table(self._s_of_eps(eps))

    def darea_deps(self, eps, *, clip: bool = True):
        """dA_N/deps (m^2/m) at contraction ``eps`` (m), vectorized; zero-order clamp outside."""
        eps = self._check(eps, clip)
        s = self._s_of_eps(eps)
        return self._table.derivative(s) / self._deps_ds(s)

    @property
    def limit_kind(self) -> str:
        """What sets ``max_contraction``: 'pulley' (a cable point reaches O) or 'taut' (an arc)."""
        return self._limit_kind

    def outline(self, eps: float = 0.0, points_per_arc: int = 48) -> np.ndarray:
        """Water boundary at contraction ``eps`` as a closed (n, 2) array of (y, z) points (m)."""
        eps = float(np.clip(eps, 0.0, self.max_contraction))
        pts = self.displaced_vertices(eps)
        out = []
        for i0, i1, a in zip(self._arc_i0, self._arc_i1, self._arc_len, strict=False):
            g0 = self._vertex_angles[i0]
            mid = g0 + 0.5 * a / self.radius  # the undeformed arc's middle: where a closed lobe bulges
            out.append(_arc_points(pts[i0], pts[i1], a, points_per_arc, mid))
        if self._has_pulley_vertex:
            # The last deformable arc ends on a fixed spot; then the boundary runs to O and back.
            out.append(pts[self._arc_i1[-1]][None, :])
            out.append(self.pulley[None, :])
        path = np.concatenate(out, axis=0)
        return np.concatenate([path, path[:1]], axis=0)

    def self_intersects(self, eps: float, points_per_arc: int = 32) -> bool:
        """True when the water boundary at ``eps`` crosses itself (two lobes overlap).

        Eq 4 then counts the overlap twice: the lobes are drawn independently (eqs 1-3) and nothing
        in the paper's model keeps them apart.
        """
        return _polygon_self_intersects(self.outline(eps, points_per_arc))

    @property
    def self_intersection_eps(self) -> float | None:
        """The smallest contraction (m) at which two lobes overlap, or None if none do before
        ``max_contraction``.

        Found on polylines of 32 and 64 points per arc (a grid of 32 contractions, then bisection)
        and extrapolated to the smooth arcs: the polyline's onset converges as 1 / points (P1:
        15.29, 14.59, 14.25, 14.08, 14.00 mm for 16 ... 256 points; extrapolated 13.91 mm).
        """
        if not hasattr(self, "_self_intersection"):
            grid = np.linspace(0.0, self.max_contraction, 17)
            hit = next((i for i, e in enumerate(grid) if self.self_intersects(e, 32)), None)
            onset = None
            if hit is not None:
                coarse = self._bisect_overlap(grid[hit - 1], grid[hit], 32)
                lo = 0.8 * coarse  # finer polylines overlap earlier, by a few percent
                fine = coarse if self.self_intersects(lo, 64) else self._bisect_overlap(lo, coarse, 64)
                onset = float(2.0 * fine - coarse)
            self._self_intersection = onset
        return self._self_intersection

    def lobe_overlap_area(self, eps: float, points_per_arc: int = 256) -> float:
        """The area (m^2) eq 4 counts twice at contraction ``eps`` (m): the sum, over pairs of lobes,
        of the intersection of their circular segments.

        Each lobe's segment (its arc and chord) is a disc cut by a chord, hence convex; the
        intersection of two is clipped exactly (Sutherland-Hodgman) between their inscribed
        polygons of ``points_per_arc`` points, which converges as 1 / points^2 (P1, against 1024
        points: 256 points within 0.3% of the overlap, 1e-5 of the area). 0 where the lobes do not
        overlap.
        """
        eps = float(np.clip(eps, 0.0, self.max_contraction))
        pts = self.displaced_vertices(eps)
        segs = []
        for i0, i1, a in zip(self._arc_i0, self._arc_i1, self._arc_len, strict=False):
            mid = self._vertex_angles[i0] + 0.5 * a / self.radius
            poly = np.concatenate([_arc_points(pts[i0], pts[i1], a, points_per_arc, mid), pts[i1][None, :]])
            area = float(_shoelace(poly))
            if abs(area) > 0.0:
                segs.append(poly if area > 0 else poly[::-1])
        total = 0.0
        for i in range(len(segs)):
            for j in range(i + 1, len(segs)):
                a, b = segs[i], segs[j]
                if np.any(a.max(0) <= b.min(0)) or np.any(b.max(0) <= a.min(0)):
                    continue
                total += _convex_intersection_area(a, b)
        # Lobes meeting only at a shared vertex leave slivers of rounding size: no overlap.
        return total if total > 1e-12 * self.radius ** 2 else 0.0

    def union_area(self, eps: float) -> float:
        """The water area counted once (m^2): eq 4 minus :meth:`lobe_overlap_area` (with
        ``lobes="union"`` this is :meth:`area` itself)."""
        if self.lobes == "union":
            return float(self.area(eps))
        return float(self.area(eps)) - self.lobe_overlap_area(eps)

    def _bisect_overlap(self, lo: float, hi: float, points_per_arc: int) -> float:
        """First overlap in (lo, hi] (none at lo, one at hi), to 1e-4 of the limit."""
        while hi - lo > 1e-4 * self.max_contraction:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if self.self_intersects(mid, points_per_arc) else (mid, hi)
        return float(hi)

    def solid_outline(self, points: int = 48) -> np.ndarray | None:
        """Outline of the solid region between the fixed spots and the pulley, or None."""
        if self._solid_arc is None:
            return None
        g = np.deg2rad(np.linspace(self._solid_arc[0], self._solid_arc[1], points))
        arc = self.radius * np.stack([np.cos(g), np.sin(g)], axis=1)
        return np.concatenate([arc, self.pulley[None, :], arc[:1]], axis=0)

    def __repr__(self) -> str:
        return (
            f"CrossSection(radius={self.radius!r}, cable_angles_deg={self.cable_angles_deg!r},"
            f" fixed_angles_deg={self.fixed_angles_deg!r}, pulley={tuple(self.pulley.tolist())!r})"
        )


def _arc_points(p0: np.ndarray, p1: np.ndarray, arc: float, n: int, mid_angle: float) -> np.ndarray:
    """Points on the circular arc of length ``arc`` from p0 to p1 (p1 excluded), bulging outward.

    Outward is to the right of p0 -> p1 for the counter-clockwise boundary; a closed lobe (p0 = p1)
    bulges toward ``mid_angle`` (rad), the direction of the middle of its undeformed arc.
    """
    d = p1 - p0
    m = float(np.hypot(*d))
    if m >= arc:
        t = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
        return p0 + t * d
    x = float(solve_half_angle(np.array(m / arc)))
    beta = 2.0 * x
    r = arc / beta
    if m > 1e-12 * arc:
        normal_out = np.array([d[1], -d[0]]) / m
    else:
        normal_out = np.array([math.cos(mid_angle), math.sin(mid_angle)])
    centre = 0.5 * (p0 + p1) - normal_out * r * math.cos(x)
    th0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    th = th0 + np.linspace(0.0, beta, n, endpoint=False)
    return centre + r * np.stack([np.cos(th), np.sin(th)], axis=1)


def _polygon_self_intersects(path: np.ndarray) -> bool:
    """Whether a closed polyline (first point repeated last) has two non-adjacent edges that cross
    properly (touching at a point, as lobes meeting at the pulley do, is not a crossing)."""
    a, b = path[:-1], path[1:]
    n = a.shape[0]

    def orient(p, q, r):  # sign of the cross product (q - p) x (r - p), broadcast over pairs
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    A, B = a[:, None, :], b[:, None, :]
    C, D = a[None, :, :], b[None, :, :]
    cross = (orient(A, B, C) * orient(A, B, D) < 0) & (orient(C, D, A) * orient(C, D, B) < 0)
    i, j = np.nonzero(np.triu(cross, 2))
    far = (j - i) % n > 1
    far &= (i - j) % n > 1
    return bool(far.any())


def _convex_intersection_area(subject: np.ndarray, clip: np.ndarray) -> float:
    """Area of the intersection of two convex counter-clockwise polygons (m^2), by clipping
    ``subject`` with each edge of ``clip`` (Sutherland-Hodgman; exact for polygons)."""
    out = subject
    nxt_clip = np.roll(clip, -1, axis=0)
    for a, b in zip(clip, nxt_clip, strict=True):
        if out.shape[0] < 3:
            return 0.0
        e = b - a
        side = e[0] * (out[:, 1] - a[1]) - e[1] * (out[:, 0] - a[0])  # >= 0: inside (left of a -> b)
        nxt = np.roll(out, -1, axis=0)
        side_n = np.roll(side, -1)
        inside = side >= 0.0
        crossing = inside != (side_n >= 0.0)
        denom = np.where(crossing, side - side_n, 1.0)
        cut = out + (side / denom)[:, None] * (nxt - out)
        out = np.stack([out, cut], axis=1)[np.stack([inside, crossing], axis=1)]
    return float(_shoelace(out)) if out.shape[0] >= 3 else 0.0
