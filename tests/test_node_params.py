"""The robot nodes' shared parameters, and the ROS 2 package's files, with no ROS installed."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

from guardrl.node_params import (
    META_KEYS,
    POLICY_NODE,
    POSE_TOPIC,
    SIM_LIMO,
    PolicyNodeParams,
    SimLimoParams,
    onboard,
    read_params,
    sim_plant,
)

REPO = Path(__file__).resolve().parents[1]
POLICY = REPO / "docs" / "policies" / "laptop_sac_seed0.npz"
PACKAGE = REPO / "ros" / "guardrl_limo_ros2"


def _read(table, given: dict, ros: str = "ros2", unknown=()):
    return read_params(table, given.get, ros, list(unknown))


@pytest.mark.parametrize("ros", ["ros1", "ros2"])
def test_defaults_and_each_ros_motion_capture_topic(ros):
    p = _read(POLICY_NODE, {"policy": str(POLICY)}, ros)
    assert isinstance(p, PolicyNodeParams)
    assert p.pose_topic == POSE_TOPIC[ros] and p.goal == [0.5, 0.5] and p.cbf is True and p.rate is None
    s = _read(SIM_LIMO, {"start": [0, 0, 0]}, ros)
    assert isinstance(s, SimLimoParams) and s.pose_topic == POSE_TOPIC[ros] and s.start == [0.0, 0.0, 0.0]


def test_an_integer_is_taken_for_a_number_and_a_string_for_a_bool():
    p = _read(POLICY_NODE, {"policy": "x.npz", "max_speed": 1, "goal": (1, 0), "cbf": "false", "seed": 3})
    assert p.max_speed == 1.0 and isinstance(p.max_speed, float) and p.goal == [1.0, 0.0] and p.cbf is False
    assert p.seed == 3


@pytest.mark.parametrize("name,value,words", [
    ("goal", [0.5], "'goal' must be a list of 2 finite numbers"),
    ("goal", [0.5, float("nan")], "'goal' must be a list of 2 finite numbers"),
    ("origin", "0 0 0", "'origin' must be a list of 3 finite numbers"),
    ("cbf", "yes", "'cbf' must be true or false"),
    ("cbf", 1, "'cbf' must be true or false"),
    ("seed", 1.5, "'seed' must be an integer"),
    ("max_speed", True, "'max_speed' must be a finite number"),
    ("rate", -10.0, "'rate' must be > 0"),
    ("zero_ticks", -1, "'zero_ticks' must be >= 0"),
    ("pose_type", "Pose", "'pose_type' must be one of ['PoseStamped', 'Odometry']"),
    ("bag", 3, "'bag' must be a string"),
])
def test_a_bad_value_is_refused_naming_the_parameter(name, value, words):
    with pytest.raises(ValueError) as err:
        _read(POLICY_NODE, {"policy": "x.npz", name: value})
    assert words in str(err.value)


def test_a_missing_required_or_an_unknown_parameter_is_refused():
    with pytest.raises(ValueError, match="parameter 'policy' is required"):
        _read(POLICY_NODE, {})
    with pytest.raises(ValueError, match="parameter 'start' is required"):
        _read(SIM_LIMO, {})
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['max_sped'\]"):
        _read(POLICY_NODE, {"policy": "x.npz"}, unknown=["max_sped"])


def test_the_tables_name_their_dataclasses_fields():
    from dataclasses import fields

    assert [f.name for f in fields(PolicyNodeParams)] == list(POLICY_NODE)
    assert [f.name for f in fields(SimLimoParams)] == list(SIM_LIMO)
    assert all(p.doc for p in (*POLICY_NODE.values(), *SIM_LIMO.values()))


def test_onboard_builds_the_controller_the_policy_was_trained_for():
    board = onboard(_read(POLICY_NODE, {"policy": str(POLICY), "cbf": False, "seed": 7, "max_speed": 0.5}))
    assert board.period == board.actor.env.dt and board.controller.use_cbf is False
    assert board.controller.limits.max_speed == 0.5
    assert set(META_KEYS) <= set(board.meta) and board.meta["seed"] == 7 and board.meta["mode"] == "without_cbf"
    assert board.meta["method"] == board.actor.meta["method"] and len(board.meta["policy_sha256"]) == 64
    with pytest.raises(ValueError, match="'rate' 20.0 Hz is not the policy's training rate 10 Hz"):
        onboard(_read(POLICY_NODE, {"policy": str(POLICY), "rate": 20.0}))


def test_the_simulated_limos_plant_rounds_its_latency_to_whole_periods():
    plant = sim_plant(_read(SIM_LIMO, {"start": [0.1, -0.2, 0.3], "rate": 50.0, "latency": 0.05, "seed": 3}))
    assert plant.params.control_dt == 1 / 50 and plant.params.latency_steps == 2  # 0.05 s at 50 Hz
    assert sim_plant(_read(SIM_LIMO, {"start": [0, 0, 0]})).params.latency_steps == 10  # 0.1 s at 100 Hz
    twin = sim_plant(_read(SIM_LIMO, {"start": [0.1, -0.2, 0.3], "rate": 50.0, "latency": 0.05, "seed": 3}))
    np.testing.assert_array_equal(plant.step([0.2], [0.5]), twin.step([0.2], [0.5]))  # seeded noise


def test_the_ros2_packages_params_file_holds_the_tables_defaults():
    doc = yaml.safe_load((PACKAGE / "config" / "limo.yaml").read_text())
    (section,) = doc.values()
    given = section["ros__parameters"]
    wanted = {name: POSE_TOPIC["ros2"] if name == "pose_topic" else p.default
              for name, p in POLICY_NODE.items() if not p.required and (p.default is not None or name == "pose_topic")}
    assert given == wanted
    p = _read(POLICY_NODE, {"policy": "x.npz", **given})  # and the file passes the checks
    assert p.pose_topic == POSE_TOPIC["ros2"]


def test_the_ros2_packages_entry_points_launch_file_and_data_exist():
    setup = ast.parse((PACKAGE / "setup.py").read_text())
    scripts = next(kw.value for node in ast.walk(setup) if isinstance(node, ast.Call)
                   for kw in node.keywords if kw.arg == "entry_points")
    entries = ast.literal_eval(scripts)["console_scripts"]
    assert {e.split(" = ")[0] for e in entries} == {"policy_node", "sim_limo"}
    for entry in entries:
        module, func = entry.split(" = ")[1].split(":")
        source = Path(importlib.util.find_spec(module).origin).read_text()  # found without importing rclpy
        assert f"def {func}(" in source
    for data in ("package.xml", "launch/limo.launch.py", "config/limo.yaml", "resource/guardrl_limo_ros2"):
        assert (PACKAGE / data).exists(), data
    launch = ast.parse((PACKAGE / "launch" / "limo.launch.py").read_text())
    names = {k.value for node in launch.body if isinstance(node, ast.Assign)
             and node.targets[0].id in ("STRING_ARGS", "YAML_ARGS") for k in node.value.keys}
    assert names and names <= set(POLICY_NODE), names - set(POLICY_NODE)  # every launch argument is a parameter


def test_a_ros2_node_command_line_and_environment():
    from guardrl.ros2.runner import Ros2Session, _take_domain, ros2_env

    bare = object.__new__(Ros2Session)
    args, env = bare.node_args("/a", {"policy": "/p.npz", "goal": [0.5, 0.5], "cbf": False,
                                      "params_file": "/f.yaml"})
    assert args == ["--ros-args", "-r", "__ns:=/a", "--params-file", "/f.yaml", "-p", "policy:=/p.npz",
                    "-p", "goal:=[0.5, 0.5]", "-p", "cbf:=false"] and env == {}
    assert ros2_env(5, "/logs") == {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                                    "ROS_DOMAIN_ID": "5", "ROS_LOG_DIR": "/logs"}
    (a, lock_a), (b, lock_b) = _take_domain(), _take_domain()
    try:
        assert a != b  # two sessions on one host never share a domain
    finally:
        lock_a.close(), lock_b.close()


@pytest.mark.parametrize("given, said", [
    ({"max_speed": 1e9}, r"'max_speed' \(1e\+09\) is above the Limo's own limit \(1.5\)"),
    ({"max_turn_rate": 1e9}, r"'max_turn_rate' \(1e\+09\) is above the Limo's own limit"),
    ({"time_limit": 1e12}, r"'time_limit' \(1e\+12 s\) is past 10 trained episodes \(10 x 100 s"),
    ({"goal": [2.0, 0.0]}, r"'goal' \[2.0, 0.0\] is outside the arena"),
    ({"obstacle": [0.0, -0.9]}, r"'obstacle' \[0.0, -0.9\] is outside the arena"),
    ({"goal": [0.1, 0.1]}, r"'goal' \[0.1, 0.1\] is 0.141 m from the obstacle .* cannot reach it out of collision"),
])
def test_what_the_limo_cannot_do_or_the_arena_does_not_hold_is_refused(given, said):
    """Issue 45, case 9: with max_speed 1e9 a 0.6 m motion-capture jump in 0.1 s no longer stopped the robot."""
    with pytest.raises(ValueError, match=said):
        onboard(_read(POLICY_NODE, {"policy": str(POLICY), **given}))
    onboard(_read(POLICY_NODE, {"policy": str(POLICY), "max_speed": 1.5, "time_limit": 1000.0}))  # at the limits


@pytest.mark.parametrize("name", ["pose_topic", "policy"])
def test_an_empty_topic_or_policy_is_refused_naming_it(name):
    """Issue 45, case 13: an empty pose_topic reached rclpy (an RCLError traceback)."""
    with pytest.raises(ValueError, match=rf"parameter '{name}' is empty"):
        _read(POLICY_NODE, {"policy": str(POLICY), name: ""})


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_an_existing_bag_path_is_refused_before_anything_moves(tmp_path, kind):
    """Issue 45, case 13: an existing bag path was a rosbag2 WriterError traceback (ROS 1 overwrote it)."""
    bag = tmp_path / "run1"
    bag.mkdir() if kind == "folder" else bag.write_text("")
    with pytest.raises(ValueError, match=r"parameter 'bag': .*run1 exists already"):
        _read(POLICY_NODE, {"policy": str(POLICY), "bag": str(bag)})
    assert _read(POLICY_NODE, {"policy": str(POLICY), "bag": str(tmp_path / "run2")}).bag.endswith("run2")
