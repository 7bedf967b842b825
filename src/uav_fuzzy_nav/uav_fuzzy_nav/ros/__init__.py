"""ROS 2 adapters: QoS profiles, message <-> core conversions, parameter declarations.

Only this package and the *_node modules import rclpy and message types; the core does not.
"""
