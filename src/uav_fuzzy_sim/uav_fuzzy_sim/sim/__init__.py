"""The simulated world, no ROS: Table 3 dynamics, polygons, circles and intruders with the ray
cast, scenarios, sensor faults, the closed-loop step and its compiled kernels.

May import: ``uav_fuzzy_nav``. Imported by: ``evaluation``, ``graph``.
"""
