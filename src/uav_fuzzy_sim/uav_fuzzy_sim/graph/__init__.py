"""The ROS graph tools: the sim node, its ground truth, bringup, the bag recorder and reader,
replay, the live view and the fault campaign.

May import: ``evaluation``, ``sim``, ``uav_fuzzy_nav``.
"""
