<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trb_ros</name>
  <version>0.1.0</version>
  <description>
    Live CS/FDS spectra of a metro coach on a rail on a bridge (train-rail-bridge dynamic
    flexibility method, constant vs frequency-dependent rail-pad stiffness), band-level
    acceleration summaries and MCAP recording for ROS 2 Jazzy.
  </description>
  <maintainer email="trb_ros@example.com">trb_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- trb_ros.testing, the installed helper for launch-free node tests -->
  <exec_depend>python3-pytest</exec_depend>
  <!-- Runtime dependencies without a rosdep key in ros/rosdistro (rosdep/python.yaml at
       8468e88, 2026-12-14), installed by pip from requirements.txt (pinned): mcap for
       recording, review and replay; threadpoolctl for the maths-library threads; dask,
       distributed and pyarrow for trb-sweep; foxglove (PyPI foxglove-sdk) for trb-foxglove.
       pip-only: mcap threadpoolctl dask distributed pyarrow foxglove -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
