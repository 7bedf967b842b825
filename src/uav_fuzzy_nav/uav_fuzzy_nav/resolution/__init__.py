"""Resolution stages, one file per method, swappable with the fuzzy cascade (BlueSky's split of detection,
resolution and control): each has the ``ResolutionStage`` interface (``stage.py``), sees the same
``Detection`` (same field of regard, same range) and commands the same vehicle.

* ``fuzzy``: the paper's cascade (``guidance.CascadeController``); ``fuzzy_tuned``: the same
  cascade with ``intruder_resolution: heading`` (the PTFLC steers onto the eq. 11-13 heading,
  its theta_w input scaled by ``TUNED_HEADING_GAIN``).
* ``none``: the inverse-dynamics cruise controller U_I only (the unequipped reference).
* ``geometric``: the eq. 11-13 resolution heading of the engaged intruder commanded directly;
  static obstacles inside the safety boundary: turn toward the free side.
* ``potential_field``: attraction to the waypoint plus repulsion from every scan return and
  every intruder in view (Khatib's force field, the method the paper discusses).
* ``velocity_obstacle``: the heading nearest to the waypoint whose straight-line CPA with every
  intruder in view and every scan return is at least the separation within the look-ahead.
* ``orca``: RVO2's ORCA (``pyrvo``), own-ship and intruders in view as agents, scan returns as
  static agents; its new velocity is flown as speed and heading commands.
* ``fuzzy_manoeuvre``: the cascade with the turn-rate-aware ``manoeuvre`` resolution
  (``manoeuvre.py``) and the parameters the study chose on its training set
  (``<profile>_manoeuvre.yaml``, issue 13).
* ``fuzzy_manoeuvre_static``: ``fuzzy_manoeuvre`` whose manoeuvre stage also flies its
  candidates against the scan's returns as stationary points, in place of the OAFLC's static
  path (``static_manoeuvre.py``; the paper's scenario 4 without a loss of r_a).
* ``fuzzy_bands``: the tuned cascade (heading mode, the same theta_w gain) steering onto a heading
  read off the kinematic bands (``bands.py``) instead of the eq. 11-13 one (``BandsResolution``).

A desired heading and speed become commands through the same heading law as U_I (a virtual
waypoint ahead on the desired heading), so every baseline respects the Table 3 limits.
"""
from __future__ import annotations

from .base import Baseline, heading_command  # noqa: F401
from .bands_heading import BandsResolution  # noqa: F401
from .cascade import MANOEUVRE_SUFFIX, TUNED_HEADING_GAIN  # noqa: F401
from .cruise_only import CruiseOnly  # noqa: F401
from .geometric import GeometricResolution, engaged_intruders  # noqa: F401
from .orca import Orca  # noqa: F401
from .potential_field import PotentialField  # noqa: F401
from .registry import CONTROLLERS, make_controller  # noqa: F401
from .stage import ResolutionStage  # noqa: F401
from .static_manoeuvre import StaticManoeuvre  # noqa: F401
from .velocity_obstacle import VelocityObstacle  # noqa: F401
