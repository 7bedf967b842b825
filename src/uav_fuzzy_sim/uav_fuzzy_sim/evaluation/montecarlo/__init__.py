"""``python -m uav_fuzzy_sim.montecarlo``: safety of the resolution stages over many encounters.

Runs an encounter set (``--encounters FILE`` or ``--generate N --seed S``) through the batched
in-process core for each controller (``--controller``, default all of
``uav_fuzzy_nav.resolution.CONTROLLERS``) and profile, in chunks, on ``--workers K`` local
processes or on a Dask cluster (``--scheduler ADDRESS``), with a progress bar. The core is the
compiled one (the cascade's chunks fly whole in one kernel call); ``--engine reference`` runs
the numpy reference stages instead, with the same results. Writes ``DIR/montecarlo.json``,
``DIR/report.md`` and plots.

Metrics per controller and profile (separation is centre to centre, own-ship to intruder):
``p_los`` (min separation < r_a), ``p_nmac`` (< ``--nmac-m``), ``risk_ratio`` (p_nmac / p_nmac of
``none`` on the same encounters, bootstrap 95 % interval), ``induced_los`` (encounters ``none``
passes with >= r_a that the controller does not), ``alert_rate_no_conflict`` (share of the
encounters whose unmitigated separation is >= r_a in which the controller manoeuvres),
path-length overhead, time to rejoin the route, NMACs among *resolvable* encounters
(``encounters.classify``), and outcomes by encounter class, angle and speed ratio.

*Equipped intruders* (``--intruder-controller X [X ...]``): the same encounters again with every
intruder flying controller X (``encounters.intruder_vehicle`` and ``intruder_stack``: its own
speed; its course as its mission), one row per own controller (``--equipped-controllers``,
default ``--controller``) and X (``fuzzy vs orca``), optionally on the first ``--equipped-n``
encounters. The own-ship batch and each intruder index are ``fleet.VehicleBatch``s
stepped together by ``fleet.step_agents`` (each senses the others through its own field of
regard and range); every figure comes from the true positions at every step. The reference of
their risk ratio and induced LOS stays ``none`` against unequipped intruders on the same
encounters; they add the intruder's alert rate (its mode left CRUISE), its manoeuvre rate (its
true position >= ``MANOEUVRE_M`` off its unmitigated straight-line position at some step) and
the pair's minimum separation.
"""
from __future__ import annotations

from .engine import (ENGINES, EQUIPPED_PER_ENCOUNTER, MANOEUVRE_M, PER_ENCOUNTER, OwnTruth, MixedStackStage,  # noqa: F401
                     _subset, run_chunk)
from .jobs import Job, chunks, classify_set, map_tasks, run_equipped, run_jobs, run_set  # noqa: F401
from .scoring import by_angle, summarize, summarize_equipped  # noqa: F401
from .report import plot, write_report  # noqa: F401
from .cli import SWEEPS, main  # noqa: F401
from ..statistics import bootstrap_ratio  # noqa: F401
