"""Recordings of robot runs: what the policy node writes, read back for the trajectory figure.

The policy node (:mod:`guardrl.ros1.policy_node`, :mod:`guardrl.ros2.policy_node`) records each run to a bag under the topic
names of :data:`guardrl.node_params.TOPICS`: the run's metadata (JSON: method, seed, mode, goal, obstacle, the
policy's SHA-256, the env and CBF), every pose the controller saw (arena frame), every twist
it sent, and its stop reason. :func:`read_recording` reads one with ``rosbags`` (pure Python:
a ROS 1 ``.bag`` file or a ROS 2 bag folder, from this node or from its ROS 2 twin
:mod:`guardrl.ros2.policy_node`, MCAP or SQLite storage), so the figure needs no ROS. :func:`recordings_table` makes the
trajectory table's rows (plant "real", as ``sim2real``'s plant runs) and :func:`paired_sim_runs` the simulated runs from
the same starts, which ``sim2real.gap_table`` compares.
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

import numpy as np

from guardrl.node_params import META_KEYS, MSGTYPES, TOPICS  # the nodes' facts: what a recording holds

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Recording", "find_recordings", "paired_sim_runs", "read_recording", "recording_files",
           "recordings_table", "robot_trajectories", "write_recording"]

log = logging.getLogger(__name__)

@dataclass
class Recording:
    """One run as recorded: ``poses`` ``(n, 4)`` rows ``t, x, y, theta`` (stamp seconds, arena frame),
    one per control tick, ``commands`` ``(m, 3)`` rows ``t, v, omega`` (record time), the stop
    ``reason: detail``; ``mocap`` every pose received, as ``poses``."""

    path: Path
    meta: dict[str, Any]
    poses: np.ndarray
    commands: np.ndarray
    stop: str | None
    mocap: np.ndarray | None = None
    stop_time: float | None = None
    """When the stop was recorded (the bag's time, seconds)."""

    @property
    def stop_reason(self) -> str | None:
        """The stop's reason alone (a key of ``onboard.STOP_REASONS``)."""
        return None if self.stop is None else self.stop.split(":", 1)[0]


#: A ROS 2 bag's storage files: one found without ``metadata.yaml`` beside it is a bag left unclosed.
_ROS2_STORAGE = ("*.mcap", "*.db3")


def find_recordings(folder: str | Path) -> list[Path]:
    """ROS 1 bags (``*.bag``) and ROS 2 bag folders (with ``metadata.yaml``) under ``folder``, sorted;
    a ROS 2 storage file without ``metadata.yaml`` stands for itself (reading it says why it is refused)."""
    return sorted({p.parent if p.name == "metadata.yaml" else p for p in recording_files(folder)})


def recording_files(folder: str | Path) -> list[Path]:
    """The files that stand for the recordings under ``folder`` (a ROS 2 bag by its ``metadata.yaml``,
    an unclosed one by its storage file): a workflow rule's inputs, so that a recording copied in
    reruns what reads them, and a bag the recorder never closed is refused, not skipped."""
    folder = Path(folder)
    if not folder.exists():
        return []
    unclosed = {f for pattern in _ROS2_STORAGE for f in folder.rglob(pattern) if not (f.parent / "metadata.yaml").exists()}
    return sorted(set(folder.rglob("*.bag")) | set(folder.rglob("metadata.yaml")) | unclosed)


def robot_trajectories(paths: Iterable[str | Path], cfg: Any, policies: dict[str, str | Path]) -> pd.DataFrame:
    """The trajectory table of recorded runs (plant "real") and their paired sim runs (plant "sim").

    ``paths``: recordings, or the files of :func:`recording_files`.
    """
    import pandas as pd

    recs = [read_recording(Path(p).parent if Path(p).name == "metadata.yaml" else p) for p in paths]
    if not recs:
        raise ValueError("no recordings: record runs with the policy node (docs/robot.md) or on "
                         "the simulated Limo (guardrl sim-limo), into recordings/<scale>/")
    seen: dict[str, Path] = {}
    for rec in recs:
        if rec.meta.get("dry_run"):
            raise ValueError(f"{rec.path} is a dry run (dry_run: true: no twist was sent, the robot was not "
                             "driven by the policy): move it out of the recordings folder")
        key = hashlib.sha256(json.dumps(rec.meta, sort_keys=True).encode() + rec.poses.tobytes()).hexdigest()
        if key in seen:
            raise ValueError(f"{seen[key]} and {rec.path} hold the same run (the same metadata and poses): a copy "
                             "would count twice; remove one")
        seen[key] = rec.path
    real = recordings_table(recs, cfg.env.collision_distance, cfg.env.goal_distance)
    sim = paired_sim_runs(recs, cfg, policies)
    return pd.concat([sim, real], ignore_index=True)


def read_recording(path: str | Path) -> Recording:
    """Read a recording (ROS 1 or ROS 2); a bag without the run's metadata is refused."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from guardrl.frames import quaternion_yaw

    path = Path(path)
    if path.is_file() and any(path.match(p) for p in _ROS2_STORAGE):
        raise ValueError(f"{path} is a ROS 2 bag's storage without metadata.yaml beside it (the recorder was "
                         f"stopped before it closed the bag): re-record the run, or `ros2 bag reindex {path.parent}`")
    meta, poses, mocap, commands, stop, stop_time = None, [], [], [], None, None
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            wanted = {v: k for k, v in TOPICS.items()}
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, t_ns, raw in reader.messages(connections=conns) if conns else ():
                msg = reader.deserialize(raw, conn.msgtype)
                kind = wanted[conn.topic]
                if kind == "meta":
                    meta = json.loads(msg.data)
                elif kind == "stop" and stop is None:
                    stop, stop_time = msg.data, 1e-9 * t_ns
                elif kind in ("pose", "mocap"):
                    s, p, q = msg.header.stamp, msg.pose.position, msg.pose.orientation
                    (poses if kind == "pose" else mocap).append((s.sec + 1e-9 * s.nanosec, p.x, p.y, quaternion_yaw(q.x, q.y, q.z, q.w)))
                elif kind == "cmd_vel":
                    commands.append((1e-9 * t_ns, msg.linear.x, msg.angular.z))
    except Exception as err:  # rosbags raises its own reader errors for damaged or foreign files
        raise ValueError(f"{path} is not a readable bag ({type(err).__name__}: {err})") from None
    if meta is None:
        raise ValueError(f"{path} has no {TOPICS['meta']} message: not a guardrl policy node's recording")
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: its {TOPICS['meta']} is a {type(meta).__name__}, not the run's metadata mapping")
    lacking = [k for k in META_KEYS if k not in meta]
    if lacking:
        raise ValueError(f"{path}: its {TOPICS['meta']} lacks {lacking} (a policy node's recording has {list(META_KEYS)})")
    for key in ("goal", "obstacle"):
        value = meta[key]
        if (not isinstance(value, list) or len(value) != 2 or any(isinstance(v, bool) for v in value)
                or not all(isinstance(v, (int, float)) and np.isfinite(v) for v in value)):
            raise ValueError(f"{path}: its metadata's {key} is {value!r}, not 2 finite numbers")
    if meta["mode"] not in ("with_cbf", "without_cbf"):
        raise ValueError(f"{path}: its metadata's mode is {meta['mode']!r}, not with_cbf or without_cbf")
    stamps = np.array([p[0] for p in poses], dtype=np.float64)
    back = np.flatnonzero(np.diff(stamps) < 0) if len(stamps) > 1 else np.array([], dtype=int)
    if len(back):  # a tick may reuse the last pose (its stamp repeats); a stamp going back is a broken clock
        i = int(back[0]) + 1
        raise ValueError(f"{path}: the pose stamps go backwards (pose {i} at {stamps[i]:.3f} s after "
                         f"{stamps[i - 1]:.3f} s, in record order): the pairing would start from the wrong pose; "
                         "re-record it")
    return Recording(path, meta, np.array(poses, dtype=np.float64).reshape(-1, 4),
                     np.array(commands, dtype=np.float64).reshape(-1, 3), stop,
                     np.array(mocap, dtype=np.float64).reshape(-1, 4), stop_time)


def write_recording(path: str | Path, rec: Recording, fmt: str = "ros1") -> Path:
    """Write ``rec`` as the policy node records a run: a ROS 1 ``.bag`` file or a ROS 2 bag folder.

    For data from elsewhere (another logger) and for the tests; the ROS 1 node itself writes
    with ``rosbag``, the ROS 2 node (:mod:`guardrl.ros2.policy_node`) with rosbags, MCAP storage. Poses are stamped with their ``t``; the other messages
    get their row's time (the stop: ``rec.stop_time``, else the last pose's).
    """
    from rosbags.typesys import Stores, get_typestore

    from guardrl.frames import yaw_quaternion

    if fmt not in ("ros1", "ros2"):
        raise ValueError(f"fmt must be 'ros1' or 'ros2', got {fmt!r}")
    ts = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    T = ts.types
    serialize = ts.serialize_ros1 if fmt == "ros1" else ts.serialize_cdr

    def stamp(t: float):
        sec = int(np.floor(t))
        return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)

    def pose_msg(t: float, x: float, y: float, yaw: float):
        head = dict(stamp=stamp(t), frame_id="arena") | ({"seq": 0} if fmt == "ros1" else {})
        q = yaw_quaternion(yaw) if np.isfinite(yaw) else (float("nan"),) * 4
        return T["geometry_msgs/msg/PoseStamped"](
            header=T["std_msgs/msg/Header"](**head),
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                             orientation=T["geometry_msgs/msg/Quaternion"](*q)))

    def vec(x: float = 0.0, z: float = 0.0):
        return T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=z)

    string = T["std_msgs/msg/String"]
    t_start = float(rec.poses[0, 0]) if len(rec.poses) else 0.0
    rows = [(t_start, "meta", string(data=json.dumps(rec.meta, sort_keys=True)))]
    rows += [(float(t), "pose", pose_msg(t, x, y, th)) for t, x, y, th in rec.poses]
    rows += [(float(t), "mocap", pose_msg(t, x, y, th)) for t, x, y, th in (rec.mocap if rec.mocap is not None else [])]
    rows += [(float(t), "cmd_vel", T["geometry_msgs/msg/Twist"](linear=vec(x=v), angular=vec(z=w)))
             for t, v, w in rec.commands]
    if rec.stop is not None:
        t_stop = rec.stop_time if rec.stop_time is not None else float(rec.poses[-1, 0])
        rows.append((t_stop, "stop", string(data=rec.stop)))
    rows.sort(key=lambda r: r[0])
    path = Path(path)
    if fmt == "ros1":
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)  # as guardrl.ros2's node writes
    with writer:
        conns = {k: writer.add_connection(TOPICS[k], MSGTYPES[k], typestore=ts) for k in TOPICS}
        for t, kind, msg in rows:
            writer.write(conns[kind], int(round(t * 1e9)), serialize(msg, MSGTYPES[kind]))
    return path


def recordings_table(recs: Iterable[Recording], collision_distance: float, goal_distance: float) -> pd.DataFrame:
    """The trajectory table's rows of recorded runs: plant "real", one row per control tick's pose.

    ``start`` numbers the runs of each method and mode in the order given; ``t`` is the control
    tick (as the simulated runs' step), ``time_s`` the seconds since the first; the ``outcome`` is
    judged from the recorded poses as ``sim2real`` judges the plant's ("hit" wins over "goal").
    """
    import pandas as pd

    from guardrl.trajectories import outcome

    parts, count = [], {}
    for rec in recs:
        key = (rec.meta["method"], rec.meta["mode"])
        k = count[key] = count.get(key, -1) + 1
        finite = np.all(np.isfinite(rec.poses), axis=1)
        pose, tick = rec.poses[finite], np.flatnonzero(finite)  # a non-finite pose's tick is left out, not renumbered
        if len(pose) == 0:
            raise ValueError(f"{rec.path} holds no finite pose")
        if not finite.all():
            log.warning("%s: %d of %d poses are not finite; their ticks are left out (the rest keep their ticks)",
                        rec.path, int((~finite).sum()), len(finite))
        xy = pose[:, 1:3]
        hit = bool(np.any(np.linalg.norm(xy - np.asarray(rec.meta["obstacle"]), axis=1) < collision_distance))
        goal = rec.stop_reason == "goal_reached" or bool(
            np.any(np.linalg.norm(xy - np.asarray(rec.meta["goal"]), axis=1) <= goal_distance))
        parts.append(pd.DataFrame({"method": key[0], "seed": rec.meta.get("seed"), "plant": "real", "mode": key[1],
                                   "start": k, "t": tick, "x": xy[:, 0], "y": xy[:, 1],
                                   "theta": pose[:, 3], "time_s": pose[:, 0] - pose[0, 0],
                                   "outcome": outcome(hit, goal), "stop": rec.stop_reason,
                                   "recording": rec.path.name, "left_out": int((~finite).sum())}))
    if not parts:
        raise ValueError("no recordings to tabulate")
    return pd.concat(parts, ignore_index=True)


def paired_sim_runs(recs: list[Recording], cfg: Any, policies: dict[str, str | Path]) -> pd.DataFrame:
    """The simulated (unicycle) runs from each recording's first pose, goal and obstacle: plant "sim".

    ``policies`` maps a method to its exported NumPy policy; a recording made with another
    policy file (its ``policy_sha256``) is refused, naming the recording.
    """
    import pandas as pd

    from guardrl.onboard import NumpyActor, file_sha256
    from guardrl.trajectories import sim_trajectories

    actors = {m: NumpyActor.load(p) for m, p in policies.items()}
    shas = {m: file_sha256(p) for m, p in policies.items()}
    parts, count = [], {}
    for rec in recs:
        method, mode = rec.meta["method"], rec.meta["mode"]
        if method not in actors:
            raise ValueError(f"{rec.path} was recorded with method {method!r}, which has no policy here")
        sha = shas[method]
        if sha != rec.meta.get("policy_sha256"):
            raise ValueError(f"{rec.path} was recorded with another {method} policy (sha256 {rec.meta.get('policy_sha256')}"
                             f", this scale's is {sha}): copy in the recordings of this scale's policies")
        k = count[(method, mode)] = count.get((method, mode), -1) + 1
        finite = rec.poses[np.all(np.isfinite(rec.poses), axis=1)]
        run = sim_trajectories(actors[method], cfg, mode, starts=finite[:1, 1:4],
                               goal=rec.meta["goal"], obstacle=rec.meta["obstacle"])
        run["start"] = k
        run.insert(0, "seed", rec.meta.get("seed"))
        run.insert(0, "method", method)
        parts.append(run)
    return pd.concat(parts, ignore_index=True)
