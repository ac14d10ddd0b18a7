"""guardrl_limo_ros2 for a colcon workspace (ament_python): the entry points, the launch file, the params file.

The nodes themselves are guardrl's (``guardrl.ros2``): the interpreter the workspace's entry
points run under must import guardrl's ``src`` and its robot dependencies (docs/robot.md, "ROS 2 (Jazzy)").
"""

from setuptools import setup

PACKAGE = "guardrl_limo_ros2"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", ["launch/limo.launch.py"]),
        (f"share/{PACKAGE}/config", ["config/limo.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="guardrl's policy node and simulated Limo on ROS 2",
    license="MIT",
    entry_points={"console_scripts": ["policy_node = guardrl.ros2.policy_node:main",
                                      "sim_limo = guardrl.ros2.sim_limo:main"]},
)
