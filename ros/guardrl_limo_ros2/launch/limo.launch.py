"""The policy node on a Limo (ROS 2): ros2 launch guardrl_limo_ros2 limo.launch.py policy:=/abs/seed0.npz

Start the Limo's driver first (``ros2 launch limo_base limo_base.launch.py``) and the motion
capture client (``ros2 launch vrpn_mocap client.launch.yaml server:=<ip>``). The node reads
config/limo.yaml (``params_file:=`` another), then the arguments below over it.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

#: Launch arguments passed to the node as parameters of the same name (strings kept as strings).
STRING_ARGS = {"policy": None, "pose_topic": "/vrpn_mocap/limo/pose", "pose_type": "PoseStamped", "bag": ""}
#: Launch arguments read as YAML (booleans).
YAML_ARGS = {"cbf": "true", "dry_run": "false"}


def generate_launch_description() -> LaunchDescription:
    args = [DeclareLaunchArgument(name, **({} if default is None else {"default_value": default}))
            for name, default in (STRING_ARGS | YAML_ARGS).items()]
    args += [DeclareLaunchArgument("namespace", default_value=""),
             DeclareLaunchArgument("params_file", default_value=PathJoinSubstitution(
                 [FindPackageShare("guardrl_limo_ros2"), "config", "limo.yaml"]))]
    overrides = {name: ParameterValue(LaunchConfiguration(name), value_type=str) for name in STRING_ARGS}
    overrides |= {name: LaunchConfiguration(name) for name in YAML_ARGS}
    node = Node(package="guardrl_limo_ros2", executable="policy_node", name="guardrl_policy",
                namespace=LaunchConfiguration("namespace"), output="screen",
                parameters=[LaunchConfiguration("params_file"), overrides])
    return LaunchDescription([*args, node])
