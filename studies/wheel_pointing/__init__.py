"""A wheel-pointing attitude scenario shared by ``bench-closed-loop`` and ``ch07-montecarlo`` (not a study).

It lives with the studies, not in the library, because it is a scenario: a truth (rigid body, pyramid of
four reaction wheels, disturbance torque), a sensor, the actuator electronics and a benchmark-sized
star-tracker-only controller assembled into a :class:`emcraft.sim.closed_loop.ClosedLoop`; it joins
``sim`` (the loop) with a pole-placement design, which the library's layering keeps apart
(``design`` and ``sim`` never import each other). The general EMC toolkit is :mod:`emcraft.design.emc`.
See :mod:`.loop`. Canuto et al. (2018), Sec 7.6.
"""

from .loop import ORBIT_RATE, LoopDesign, attitude_loop, initial_state, pointing_error

__all__ = ["ORBIT_RATE", "LoopDesign", "attitude_loop", "initial_state", "pointing_error"]
