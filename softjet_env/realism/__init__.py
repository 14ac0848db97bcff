"""What a real vehicle adds to the simulation: sensors, actuation and sensing delays, currents
that vary, and domain randomization from a file (docs/REALISM.md).

A layer between sim/ and envs/: it knows the simulators' state only as arrays the caller passes,
and nothing of Gymnasium. ``realism.sensors``, ``realism.delays`` and ``realism.currents`` are the
models (vectorized over N vehicles, seeded per vehicle, ``realism.noise``); ``realism.config``
reads a realism file (sensors, delays, current) and ``realism.randomization`` a randomization
file (ranges of every coefficient, the sensor noise, the delays and the current statistics).
"""

from .config import Realism, load_realism, realism_from_mapping
from .currents import Current, GaussMarkov
from .delays import DeadTime, DelayPath, FirstOrderLag
from .randomization import (
           RandomizationFile,
           Ranges,
           load_randomization,
           randomization_from_mapping,
           vehicle_variant,
)
from .sensors import Channel, ChannelSpec, SensorSuite

__all__ = ["Channel", "ChannelSpec", "Current", "DeadTime", "DelayPath", "FirstOrderLag", "GaussMarkov",
           "RandomizationFile", "Ranges", "Realism", "SensorSuite", "load_randomization", "load_realism",
           "randomization_from_mapping", "realism_from_mapping", "vehicle_variant"]
