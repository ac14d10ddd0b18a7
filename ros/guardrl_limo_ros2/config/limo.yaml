# guardrl's policy node on a Limo (ROS 2): its parameters at their defaults, for
#   ros2 run guardrl_limo_ros2 policy_node --ros-args --params-file limo.yaml -p policy:=/abs/seed0.npz
# or the launch file (launch/limo.launch.py), which reads this file. The table of parameters is
# guardrl.node_params.POLICY_NODE; tests/test_node_params.py keeps this file equal to its defaults.
# Left out, as they default to the policy's or the robot's values (set them here to override):
#   policy (required), rate, time_limit, max_speed, max_turn_rate, method, seed.
/**/guardrl_policy:
  ros__parameters:
    goal: [0.5, 0.5]
    obstacle: [0.0, 0.0]
    cbf: true
    pose_topic: /vrpn_mocap/limo/pose
    pose_type: PoseStamped
    origin: [0.0, 0.0, 0.0]
    first_pose_timeout: 5.0
    dry_run: false
    bag: ""
    start_at: 0.0
    zero_ticks: 5
