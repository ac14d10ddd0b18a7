"""Recordings without ROS: ROS 1 and ROS 2 bags written and read with rosbags, and their tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from guardrl.config_loader import from_dict
from guardrl.onboard import file_sha256
from guardrl.recordings import (Recording, find_recordings, paired_sim_runs, read_recording, recording_files,
                                recordings_table, robot_trajectories, write_recording)

POLICY = Path(__file__).resolve().parents[1] / "docs" / "policies" / "laptop_sac_seed0.npz"
CFG = from_dict({})


def recording(path: str = "run", through_obstacle: bool = False, goal: bool = False, mode: str = "with_cbf") -> Recording:
    """A straight run at 0.2 m/s from (-0.6, -0.5), 10 Hz, ending at the goal or in the arena's wall."""
    n = 30
    t = 1_797_000_000.0 + 0.1 * np.arange(n)
    y0 = 0.0 if through_obstacle else -0.5
    x = -0.6 + 0.02 * np.arange(n) if not goal else np.full(n, 0.6)
    y = np.full(n, y0) if not goal else np.linspace(-0.5, 0.46, n)
    poses = np.c_[t, x, y, np.full(n, 0.1)]
    mocap = np.c_[t[:-1] + 0.05, x[:-1] + 0.01, y[:-1], np.full(n - 1, 0.1)]
    commands = np.c_[t + 0.01, np.full(n, 0.2), np.linspace(-0.7, 0.7, n)]
    meta = {"method": "sac", "seed": 0, "mode": mode, "goal": [0.5, 0.5], "obstacle": [0.0, 0.0],
            "policy_sha256": file_sha256(POLICY)}
    stop = "goal_reached: at (0.6, 0.46)" if goal else "left_arena: at (0.76, -0.5)"
    return Recording(Path(path), meta, poses, commands, stop, mocap, float(t[-1] + 0.02))


@pytest.mark.parametrize("fmt", ["ros1", "ros2"])
def test_a_recording_reads_back_exactly(tmp_path, fmt):
    rec = recording()
    path = write_recording(tmp_path / ("run.bag" if fmt == "ros1" else "run"), rec, fmt)
    got = read_recording(path)
    assert got.meta == rec.meta and got.stop == rec.stop and got.stop_reason == "left_arena"
    for name in ("poses", "mocap", "commands"):
        np.testing.assert_allclose(getattr(got, name), getattr(rec, name), atol=1e-6, err_msg=name)
    assert got.stop_time == pytest.approx(rec.stop_time, abs=1e-6)


def test_both_formats_are_found_in_a_folder(tmp_path):
    write_recording(tmp_path / "a.bag", recording(), "ros1")
    write_recording(tmp_path / "sub" / "b", recording(), "ros2")
    found = find_recordings(tmp_path)
    assert [p.name for p in found] == ["a.bag", "b"]
    assert find_recordings(tmp_path / "missing") == []


def test_a_bag_without_the_runs_metadata_or_no_bag_is_refused(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer(tmp_path / "other.bag") as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        w.write(c, 1, ts.serialize_ros1(ts.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    with pytest.raises(ValueError, match="no /guardrl/meta message"):
        read_recording(tmp_path / "other.bag")
    (tmp_path / "junk.bag").write_bytes(b"#ROSBAG V2.0\nnot really")
    with pytest.raises(ValueError, match="junk.bag is not a readable bag"):
        read_recording(tmp_path / "junk.bag")


@pytest.mark.parametrize("kind, want", [("miss", "out"), ("through", "hit"), ("goal", "goal")])
def test_the_outcome_is_judged_from_the_recorded_poses(kind, want):
    rec = recording(through_obstacle=kind == "through", goal=kind == "goal")
    table = recordings_table([rec], CFG.env.collision_distance, CFG.env.goal_distance)
    assert set(table["outcome"]) == {want} and set(table["plant"]) == {"real"}
    assert len(table) == len(rec.poses) and table["t"].tolist() == list(range(len(rec.poses)))
    np.testing.assert_allclose(table["time_s"], rec.poses[:, 0] - rec.poses[0, 0])


def test_runs_are_numbered_per_method_and_mode():
    recs = [recording("a"), recording("b", mode="without_cbf"), recording("c")]
    table = recordings_table(recs, CFG.env.collision_distance, CFG.env.goal_distance)
    firsts = table.groupby("recording")[["mode", "start"]].first()
    assert firsts.loc["a"].tolist() == ["with_cbf", 0] and firsts.loc["c"].tolist() == ["with_cbf", 1]
    assert firsts.loc["b"].tolist() == ["without_cbf", 0]


def test_paired_sim_runs_start_where_the_robot_did():
    rec = recording()
    sim = paired_sim_runs([rec], CFG, {"sac": POLICY})
    assert set(sim["plant"]) == {"sim"} and set(sim["method"]) == {"sac"}
    np.testing.assert_allclose(sim[["x", "y", "theta"]].iloc[0], rec.poses[0, 1:], atol=1e-12)


def test_a_recording_of_another_policy_is_refused(tmp_path):
    other = tmp_path / "other.npz"
    other.write_bytes(POLICY.read_bytes())
    data = dict(np.load(other))
    data["meta"] = np.array(json.dumps(json.loads(str(data["meta"])) | {"seed": 9}))
    np.savez(other, **data)
    with pytest.raises(ValueError, match="recorded with another sac policy"):
        paired_sim_runs([recording()], CFG, {"sac": other})
    with pytest.raises(ValueError, match="method 'sac', which has no policy here"):
        paired_sim_runs([recording()], CFG, {"cbf_filter": POLICY})


def test_the_robot_table_pairs_each_recording_with_a_sim_run(tmp_path):
    from guardrl.sim2real import gap_table

    write_recording(tmp_path / "a.bag", recording(), "ros1")
    write_recording(tmp_path / "b", recording(through_obstacle=True), "ros2")
    files = recording_files(tmp_path)
    assert [p.name for p in files] == ["a.bag", "metadata.yaml"]
    table = robot_trajectories(files, CFG, {"sac": POLICY})
    assert table.groupby(["plant", "start"]).ngroups == 4
    assert table[table["plant"] == "real"].groupby("start")["outcome"].first().tolist() == ["out", "hit"]
    gap = gap_table(table)
    assert gap["starts"].tolist() == [2] and 0 <= gap["outcome_agreement"].item() <= 1
    with pytest.raises(ValueError, match="no recordings: record runs"):
        robot_trajectories([], CFG, {"sac": POLICY})


def test_non_finite_poses_keep_the_pairing_by_tick_and_are_said(tmp_path):
    """Issue 33: NaN rows were dropped and the ticks renumbered, so sim and real were paired
    shifted (mean distance 0.000 -> 0.016) without a word. Now the ticks stay, the pairing is by
    tick, and robot_gap.md says how many poses were left out."""
    from guardrl.sim2real import write_gap_table

    clean = recording()
    sim = paired_sim_runs([clean], CFG, {"sac": POLICY})
    # "real" = the paired sim run itself: the distance is 0 exactly when the pairing is right
    real = sim.assign(plant="real")
    holed = real.copy()
    holed = holed[~holed["t"].isin([3, 4, 5])]
    from guardrl.sim2real import gap_table

    both = gap_table(pd.concat([sim, holed], ignore_index=True))
    assert both["mean_distance_m"].item() == 0.0  # by tick: the gap shifts nothing
    rec = recording()
    rec.poses[[3, 4], 1] = np.nan
    table = recordings_table([rec], CFG.env.collision_distance, CFG.env.goal_distance)
    assert table["t"].tolist() == [t for t in range(len(rec.poses)) if t not in (3, 4)]
    assert set(table["left_out"]) == {2}
    traj = pd.concat([paired_sim_runs([rec], CFG, {"sac": POLICY}), table], ignore_index=True)
    md = tmp_path / "gap.md"
    write_gap_table(traj, tmp_path / "gap.csv", md)
    assert "2 recorded poses were not finite" in md.read_text()


@pytest.mark.parametrize("damage, said", [("reversed", "go backwards"), ("no_mode", r"lacks \['mode'\]"),
                                          ("list", "not the run's metadata")])
def test_a_recording_with_backward_time_or_bad_metadata_is_refused(tmp_path, damage, said):
    """Pose stamps that go backwards in record order (a clock that ran back: the run would be
    paired from the wrong pose), or metadata without the run's keys, are refused naming the file
    (issue 33). A repeated stamp (a tick that reused the last pose) is not."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    rec = recording()
    meta = {"list": [1, 2], "no_mode": {k: v for k, v in rec.meta.items() if k != "mode"}}.get(damage, rec.meta)
    stamps = rec.poses[:, 0][::-1] if damage == "reversed" else rec.poses[:, 0]
    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    path = tmp_path / "r.bag"
    with Writer(path) as w:
        cm = w.add_connection("/guardrl/meta", "std_msgs/msg/String", typestore=ts)
        cp = w.add_connection("/guardrl/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        w.write(cm, 1, ts.serialize_ros1(T["std_msgs/msg/String"](data=json.dumps(meta)), "std_msgs/msg/String"))
        for k, (t, (_, x, y, _th)) in enumerate(zip(stamps, rec.poses)):  # record time always increases
            head = T["std_msgs/msg/Header"](seq=0, stamp=T["builtin_interfaces/msg/Time"](
                sec=int(t), nanosec=int(round((t - int(t)) * 1e9)) % 1_000_000_000), frame_id="arena")
            msg = T["geometry_msgs/msg/PoseStamped"](header=head, pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
            w.write(cp, 10 + k, ts.serialize_ros1(msg, "geometry_msgs/msg/PoseStamped"))
    with pytest.raises(ValueError, match=said) as err:
        read_recording(path)
    assert "r.bag" in str(err.value)
    if damage == "reversed":  # the same run with one repeated stamp reads
        rec.poses[5, 0] = rec.poses[4, 0]
        assert len(read_recording(write_recording(tmp_path / "ok.bag", rec, "ros1")).poses) == len(rec.poses)


@pytest.mark.parametrize("meta, said", [
    ({"goal": [float("nan"), 0.5]}, r"metadata's goal is \[nan, 0.5\], not 2 finite numbers"),
    ({"obstacle": [0.0]}, r"metadata's obstacle is \[0.0\], not 2 finite numbers"),
    ({"mode": "with-cbf"}, r"metadata's mode is 'with-cbf'"),
])
def test_a_recording_whose_goal_or_mode_is_not_a_runs_is_refused(tmp_path, meta, said):
    """Issue 45, case 8: a goal of NaN in the metadata was accepted."""
    rec = recording()
    rec.meta.update(meta)
    with pytest.raises(ValueError, match=said):
        read_recording(write_recording(tmp_path / "r.bag", rec, "ros1"))


def test_a_dry_run_or_a_copied_recording_is_refused_naming_it(tmp_path):
    """Issue 45, case 8: a dry run was tabulated as a real run, and a bag copied twice counted twice."""
    import shutil

    dry = recording()
    dry.meta["dry_run"] = True
    (tmp_path / "dry").mkdir()
    write_recording(tmp_path / "dry" / "d.bag", dry, "ros1")
    with pytest.raises(ValueError, match=r"d.bag is a dry run"):
        robot_trajectories(recording_files(tmp_path / "dry"), CFG, {"sac": POLICY})
    (tmp_path / "twice").mkdir()
    write_recording(tmp_path / "twice" / "a", recording(), "ros2")
    shutil.copytree(tmp_path / "twice" / "a", tmp_path / "twice" / "b")
    with pytest.raises(ValueError, match=r"twice/a and .*twice/b hold the same run"):
        robot_trajectories(recording_files(tmp_path / "twice"), CFG, {"sac": POLICY})


def test_a_ros2_bag_left_unclosed_is_refused_not_skipped(tmp_path):
    """Issue 45, case 8: a bag folder without metadata.yaml (the node SIGKILLed, its .mcap 0 bytes)
    was skipped by find_recordings without a word."""
    write_recording(tmp_path / "good", recording(), "ros2")
    (tmp_path / "killed").mkdir()
    (tmp_path / "killed" / "killed_0.mcap").write_bytes(b"")
    assert tmp_path / "killed" / "killed_0.mcap" in find_recordings(tmp_path)
    with pytest.raises(ValueError, match=r"killed_0.mcap is a ROS 2 bag's storage without metadata.yaml"):
        robot_trajectories(recording_files(tmp_path), CFG, {"sac": POLICY})
