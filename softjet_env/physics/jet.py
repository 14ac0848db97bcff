"""The jet through the nozzle (paper eqs 10-13, in the dimensionally consistent form of
docs/MODEL.md, section 4): the only thrust and jet-power formulas of the package.

With Q = d(dV)/dt the volume outflow (m^3/s, outflow positive), the nozzle speed is
q = C_f Q / A_nz (eq 10 with dm/dt = rho Q) and the thrust the momentum flux
tau = sign(Q) rho C_f Q^2 / A_nz (eq 13 without its extra rho). C_f is C_f1 for outflow
and C_f2 for inflow (eqs 11a-b). Forward thrust is positive. The jet's kinetic-energy flux is
1/2 (rho |Q|) q^2 (W).

Each formula is one scalar kernel (``*_of``, floats in SI units, compiled by
:func:`softjet_env.compiled.jit`), which the shell model's kernel calls per physics step
(physics/actuator_kernel.py); the array functions below are the same kernels as numpy ufuncs
(broadcasting every argument, per-vehicle constants included).
"""

from __future__ import annotations

import numpy as np

from .. import compiled
from .constants import RHO_WATER

_jit = compiled.jit(nogil=True)


@_jit
def coefficient_of(flow, c_f_out, c_f_in):
    """C_f by flow direction (eqs 11a-b): C_f1 for outflow (Q > 0), C_f2 for inflow."""
    return c_f_out if flow > 0.0 else c_f_in


@_jit
def nozzle_speed_of(flow, nozzle_area, c_f_out, c_f_in):
    """q = C_f Q / A_nz (m/s), eq 10, signed like Q; ``flow`` Q (m^3/s), ``nozzle_area`` (m^2)."""
    return coefficient_of(flow, c_f_out, c_f_in) * flow / nozzle_area


@_jit
def thrust_of(flow, nozzle_area, c_f_out, c_f_in, rho):
    """tau = sign(Q) rho C_f Q^2 / A_nz (N), eqs 12-13 in consistent form; ``rho`` (kg/m^3)."""
    return (rho * coefficient_of(flow, c_f_out, c_f_in)) * flow * abs(flow) / nozzle_area


@_jit
def power_of(flow, nozzle_area, c_f_out, c_f_in, rho):
    """Kinetic-energy flux of the jet 1/2 (rho |Q|) q^2 = 1/2 rho C_f^2 |Q|^3 / A_nz^2 (W), >= 0."""
    c = coefficient_of(flow, c_f_out, c_f_in)
    a = abs(flow)
    return (0.5 * rho / (nozzle_area * nozzle_area) * (c * c)) * (a * a * a)


_coefficient = compiled.vectorize(coefficient_of)
_nozzle_speed = compiled.vectorize(nozzle_speed_of)
_thrust = compiled.vectorize(thrust_of)
_power = compiled.vectorize(power_of)


def _f(x):
    return np.asarray(x, dtype=float)


def flow_coefficient(flow, c_f_out, c_f_in):
    """:func:`coefficient_of` over arrays (-)."""
    return _coefficient(_f(flow), _f(c_f_out), _f(c_f_in))


def nozzle_speed(flow, nozzle_area, c_f_out, c_f_in):
    """:func:`nozzle_speed_of` over arrays (m/s)."""
    return _nozzle_speed(_f(flow), _f(nozzle_area), _f(c_f_out), _f(c_f_in))


def jet_thrust(flow, nozzle_area, c_f_out, c_f_in, rho=RHO_WATER, *, out: np.ndarray | None = None):
    """:func:`thrust_of` over arrays (N); ``out`` receives the result (an array of the broadcast
    shape)."""
    args = (_f(flow), _f(nozzle_area), _f(c_f_out), _f(c_f_in), _f(rho))
    if out is None:
        return _thrust(*args)
    if compiled.JIT:
        return _thrust(*args, out=out)
    out[...] = _thrust(*args)  # (np.vectorize takes no out=)
    return out


def jet_power(flow, nozzle_area, c_f_out, c_f_in, rho=RHO_WATER):
    """:func:`power_of` over arrays (W)."""
    return _power(_f(flow), _f(nozzle_area), _f(c_f_out), _f(c_f_in), _f(rho))


#: The formation number (Gharib, Rambod & Shariff 1998, J. Fluid Mech. 360): a piston jet of
#: stroke ratio L/D above about 4 no longer feeds its leading vortex ring, which pinches off and
#: leaves a trailing jet behind it (docs/MODEL.md section 4).
FORMATION_NUMBER = 4.0


def stroke_ratio(volume, nozzle_area):
    """Stroke ratio L/D (-) of a pulse ejecting ``volume`` (m^3) through a round nozzle of area
    ``nozzle_area`` A_nz (m^2): the ejected column's length L = volume / A_nz over the nozzle
    diameter D = sqrt(4 A_nz / pi), i.e. volume / (A_nz D) (docs/MODEL.md section 4)."""
    a = _f(nozzle_area)
    return _f(volume) / (a * np.sqrt(4.0 * a / np.pi))


__all__ = ["FORMATION_NUMBER", "coefficient_of", "flow_coefficient", "jet_power", "jet_thrust", "nozzle_speed",
           "nozzle_speed_of", "power_of", "stroke_ratio", "thrust_of"]
