"""The evaluation, no ROS: per-step rows and metrics, the in-process and multi-UAV runners,
encounter sets, the Monte Carlo, the study, plots and the kernel warm-up.

May import: ``sim``, ``uav_fuzzy_nav``. Imported by: ``graph``.
"""
