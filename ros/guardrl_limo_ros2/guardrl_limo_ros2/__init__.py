"""The colcon package's own module: empty. Its entry points run ``guardrl.ros2.policy_node`` and ``guardrl.ros2.sim_limo``."""
