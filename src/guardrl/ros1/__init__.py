"""ROS 1 adapters (rospy) around :mod:`guardrl.onboard`: the policy node and a simulated Limo.

Run under an interpreter that has rospy (``bash scripts/setup-ros.sh`` makes ``.venv-ros``);
nothing else in guardrl imports this package. The frame conversions (:mod:`guardrl.frames`)
need no ROS and are shared with the recordings' reader (:mod:`guardrl.recordings`).
"""
