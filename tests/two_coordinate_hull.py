"""A 2-DOF hull for the tests of the reference integrator's matrix path (tests/test_reference.py,
tests/test_mutation_kills.py)."""

from __future__ import annotations

import numpy as np


class SurgePlusIdle:
    """A 2-DOF hull: surge as SurgeHull, and a second coordinate with its own mass, its own linear
    damping and no jet force. The reference integrator must carry it without disturbing surge."""

    dof = 2
    coordinates = ("x", "y")

    def __init__(self, surge):
        self.surge = surge

    def body_mass(self, water_volume):
        return self.surge.body_mass(water_volume)

    def added_mass_matrix(self, water_volume):
        out = np.zeros(np.shape(water_volume) + (2, 2))
        out[..., 0, 0] = self.surge.added_mass
        out[..., 1, 1] = 0.3
        return out

    def added_mass_rate(self, water_volume, flow):
        return np.zeros(np.shape(water_volume) + (2, 2))

    def mass_matrix(self, water_volume):
        out = self.added_mass_matrix(water_volume)
        out[..., 0, 0] += self.surge.body_mass(water_volume)
        out[..., 1, 1] += 1.0
        return out

    def drag(self, velocity):
        velocity = np.asarray(velocity, dtype=float)
        out = np.empty_like(velocity)
        out[..., 0] = self.surge.drag(velocity[..., 0])
        out[..., 1] = -2.0 * velocity[..., 1]
        return out

    def jet_force(self, thrust):
        thrust = np.asarray(thrust, dtype=float)
        return np.stack([thrust, np.zeros_like(thrust)], axis=-1)
