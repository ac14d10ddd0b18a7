<!-- The whole loop on one machine: the simulated Limo (the project's skid-steer plant behind the
     Limo's topics, motion capture at 100 Hz) and the policy node, as limo.launch runs it on the robot.
     roslaunch guardrl_limo sim_limo.launch policy:=/abs/path/seed0.npz start:="[-0.5, -0.5, 0.8]" bag:=/abs/run.bag -->
<launch>
  <arg name="policy"/>
  <arg name="start"/>
  <arg name="cbf" default="true"/>
  <arg name="bag" default=""/>
  <arg name="seed" default="0"/>
  <arg name="ns" default="/"/>
  <group ns="$(arg ns)">
    <node pkg="guardrl_limo" type="sim_limo" name="sim_limo" output="screen">
      <rosparam param="start" subst_value="true">$(arg start)</rosparam>
      <param name="seed" value="$(arg seed)"/>
      <param name="pose_topic" value="mocap/pose"/>
    </node>
  </group>
  <include file="$(dirname)/limo.launch">
    <arg name="policy" value="$(arg policy)"/>
    <arg name="cbf" value="$(arg cbf)"/>
    <arg name="pose_topic" value="mocap/pose"/>
    <arg name="bag" value="$(arg bag)"/>
    <arg name="ns" value="$(arg ns)"/>
  </include>
</launch>
