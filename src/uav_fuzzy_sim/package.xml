<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_fuzzy_sim</name>
  <version>0.1.0</version>
  <description>Point-mass UAV simulation, scenarios and fast-time runner for uav_fuzzy_nav.</description>
  <maintainer email="maintainers@uav-fuzzy-nav.org">uav_fuzzy_nav maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys follow rosdistro's rosdep/python.yaml names (python3-<pkg>); a dependency with
       no key there is pip-only: requirements.txt pins it (make venv installs it), and a comment
       says so here. -->
  <exec_depend>uav_fuzzy_nav</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- montecarlo: Dask (distributed) for clusters, with cloudpickle (a dependency of dask: the
       cluster's scheduler plugin is sent by value), tqdm for progress -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip-only: pyrvo (the ORCA baseline of montecarlo) -->
  <!-- pip-only: rosbags (bringup record, replay), mcap and mcap-ros2-support (the bags read back) -->
  <!-- pip-only: foxglove-sdk (bringup live view) -->
  <!-- pip-only: pymavlink (graph/mavlink_vehicle.py: the sim as a MAVLink vehicle) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>ament_index_python</test_depend>
  <!-- pip-only (test): scikit-fuzzy (the reference engine some tests compare against); mavsdk (an
       independent MAVLink peer that must read the sim's MAVLink vehicle) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
