"""Simulators behind one protocol (:mod:`softjet_env.sim.protocol`), always N vehicles: the MJCF hull
builder (:mod:`~softjet_env.sim.mjcf`), the hull-to-MuJoCo mapping (:mod:`~softjet_env.sim.hull_mapping`),
one MuJoCo vehicle (:class:`~softjet_env.sim.single.MujocoSimulator`), N vehicles on ``mujoco.batch``
(:class:`~softjet_env.sim.batched.BatchSimulator`), the 6-DOF backends (:mod:`~softjet_env.sim.free_body`)
and the registry that names them (:mod:`~softjet_env.sim.backends`).
"""
