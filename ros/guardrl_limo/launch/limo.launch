<!-- The policy node on a Limo: roslaunch guardrl_limo limo.launch policy:=/abs/path/seed0.npz
     (ROS_PACKAGE_PATH must hold guardrl's ros/ folder, python3 must be .venv-ros's; docs/robot.md).
     Start the Limo's driver first (roslaunch limo_bringup limo_start.launch) and the motion capture client. -->
<launch>
  <arg name="policy"/>
  <arg name="cbf" default="true"/>
  <arg name="pose_topic" default="/vrpn_client_node/limo/pose"/>
  <arg name="pose_type" default="PoseStamped"/>
  <arg name="goal" default="[0.5, 0.5]"/>
  <arg name="obstacle" default="[0.0, 0.0]"/>
  <arg name="origin" default="[0.0, 0.0, 0.0]"/>
  <arg name="dry_run" default="false"/>
  <arg name="bag" default=""/>
  <arg name="ns" default="/"/>
  <group ns="$(arg ns)">
    <node pkg="guardrl_limo" type="policy_node" name="guardrl_policy" output="screen" required="true">
      <param name="policy" value="$(arg policy)"/>
      <param name="cbf" value="$(arg cbf)"/>
      <param name="pose_topic" value="$(arg pose_topic)"/>
      <param name="pose_type" value="$(arg pose_type)"/>
      <rosparam param="goal" subst_value="true">$(arg goal)</rosparam>
      <rosparam param="obstacle" subst_value="true">$(arg obstacle)</rosparam>
      <rosparam param="origin" subst_value="true">$(arg origin)</rosparam>
      <param name="dry_run" value="$(arg dry_run)"/>
      <param name="bag" value="$(arg bag)"/>
    </node>
  </group>
</launch>
