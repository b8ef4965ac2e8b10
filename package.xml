<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>myolattice</name>
  <version>0.1.0</version>
  <description>
    Volumetric B-spline solid muscle models (Ng-Thow-Hing, Agur and McKee) as a ROS 2 node:
    message and service definitions (ActivationCommand, ControlLattice, FibreStates,
    MuscleState, ModelInfo, Reset) and the `myolattice` node executable (Rust, ros2-client).
  </description>
  <maintainer email="myolattice@example.org">myolattice developers</maintainer>
  <license>MIT OR Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <!-- Types the node publishes or subscribes to besides its own. -->
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
