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
