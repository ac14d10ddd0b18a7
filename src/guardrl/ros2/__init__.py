"""ROS 2 adapters (rclpy) around :mod:`guardrl.onboard`: the policy node and a simulated Limo.

Run under an interpreter that has rclpy (``bash scripts/setup-ros2.sh`` makes ``.venv-ros2``
from ROS 2 Jazzy's wheels); nothing else in guardrl imports this package. What the nodes share
with the ROS 1 ones (parameters, topics, frames, the recordings' topics) comes from
:mod:`guardrl.node_params`, :mod:`guardrl.frames` and :mod:`guardrl.recordings`.
"""
