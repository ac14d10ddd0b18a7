<?xml version="1.0"?>
<package format="2">
  <name>guardrl_limo</name>
  <version>0.1.0</version>
  <description>guardrl's policy node and simulated Limo (ROS 1): a trained policy and the CBF on board an AgileX Limo.</description>
  <maintainer email="guardrl@example.org">guardrl</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosbag</exec_depend>
</package>
