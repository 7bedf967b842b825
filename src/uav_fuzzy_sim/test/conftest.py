"""Fixtures of the package tests: one leased ROS domain per pytest process, ``lease_domain``
for more (uav_fuzzy_nav.testing)."""
from uav_fuzzy_nav.testing import *  # noqa: F401,F403
