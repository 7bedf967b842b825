<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_fuzzy_nav</name>
  <version>0.1.0</version>
  <description>Cascaded fuzzy reactive navigation core (Chak and Varatharajoo 2014): fuzzy engine, conflict detection and resolution, guidance.</description>
  <maintainer email="maintainers@uav-fuzzy-nav.org">uav_fuzzy_nav maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys follow rosdistro's rosdep/python.yaml names (python3-<pkg>); a dependency with
       no key there is pip-only: requirements.txt pins it (make venv installs it), and a comment
       says so here. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- the fis command plots membership functions with it -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip-only: pyrvo (RVO2's ORCA, the Monte Carlo peer baseline; imported only when used) -->
  <!-- pip-only: scikit-fuzzy (fuzzy/reference.py, the independent reference engine), with networkx -->
  <!-- pip-only: pymap3d (traffic/geodetic.py: geodetic traffic reports to the local frame) -->
  <!-- pip-only: pymavlink (the traffic node's ADS-B link and the mavlink_bridge; imported only when used) -->
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- uav_fuzzy_nav.testing: the pytest plugin (one leased ROS domain per test process) that our
       tests, and a user's tests that start our nodes, load from their conftest -->
  <exec_depend>python3-pytest</exec_depend>

  <test_depend>python3-hypothesis</test_depend>
  <!-- pip-only (test): scikit-fuzzy and pyfuzzylite (GPL-3.0, tests only), the oracles the engine
       is checked against; pymavlink (MAVLink's own encoder: test_traffic.py packs ADSB_VEHICLE with it) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
