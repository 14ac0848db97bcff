"""Physical constants of the water the vehicles swim in (SI units)."""

#: Density of the water around and inside the vehicle (kg/m^3), fresh water as in the paper's tank.
RHO_WATER = 1000.0
#: Dynamic viscosity of water (Pa s), the value MuJoCo's documentation gives for water.
MU_WATER = 0.0009

#: Gravity (m/s^2) of the 6-DOF hull's weight and buoyancy: MuJoCo's default ``gravity``, which the
#: 6-DOF backend keeps, so that weight and buoyancy cancel exactly for a neutral hull.
GRAVITY = 9.81
#: Standard gravity (m/s^2), for the dimensionless cost of transport P / (m g U) (docs/ENERGY.md).
G_STANDARD = 9.80665

__all__ = ["G_STANDARD", "GRAVITY", "MU_WATER", "RHO_WATER"]
