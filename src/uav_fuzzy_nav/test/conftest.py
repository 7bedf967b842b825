"""Fixtures of the package tests: one leased ROS domain per pytest process, ``lease_domain``
for more (uav_fuzzy_nav.testing)."""
import os

import pytest

from uav_fuzzy_nav.testing import *  # noqa: F401,F403


@pytest.fixture
def lifecycle_client():
    """A plain rclpy node (in this process's leased domain) acting as a lifecycle supervisor
    (``uav_fuzzy_nav.ros.lifecycle_client`` has its calls)."""
    import rclpy
    rclpy.init()
    node = rclpy.create_node(f"supervisor_{os.getpid()}")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


#: the longest files first (measured 2026-12-24: about 80, 40 and 25 s of a 150 s run), so that
#: none starts last on one xdist worker while the other idles (``testing.longest_first``)
LONGEST_FIRST = ("test_bad_input.py", "test_mavlink_bridge.py", "test_lifecycle.py", "test_ros_adapters.py")


def pytest_collection_modifyitems(config, items):
    longest_first(items, LONGEST_FIRST)
