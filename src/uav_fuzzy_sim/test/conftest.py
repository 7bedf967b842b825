"""Fixtures of the package tests: one leased ROS domain per pytest process, ``lease_domain``
for more (uav_fuzzy_nav.testing)."""
from uav_fuzzy_nav.testing import *  # noqa: F401,F403


#: the longest files first (measured 2026-12-24: about 105, 35 and 30 s of a 156 s run), so that
#: none starts last on one xdist worker while the other idles (``testing.longest_first``)
LONGEST_FIRST = ("test_compiled_loop.py", "test_study.py", "test_bag_replay.py", "test_liveview.py",
                 "test_scenarios_runner.py", "test_montecarlo_equipped.py")


def pytest_collection_modifyitems(config, items):
    longest_first(items, LONGEST_FIRST)
