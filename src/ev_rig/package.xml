<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ev_rig</name>
  <version>0.1.0</version>
  <description>Composition of the EV drive rig: scenarios, the composed one-process runner, bag analysis (paper Table 3 metrics, ripple, energy) and plots.</description>
  <maintainer email="rig@example.org">EV drive SIL rig maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ev_common</exec_depend>
  <exec_depend>ev_plant</exec_depend>
  <exec_depend>ev_controllers</exec_depend>
  <exec_depend>ev_driver</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
