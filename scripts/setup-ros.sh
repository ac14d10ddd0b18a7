#!/usr/bin/env bash
# ROS 1 for the robot nodes (issue 18): Debian's packages (bookworm ships ROS 1 for its Python
# 3.11), and .venv-ros, the interpreter the nodes run under: Debian's Python with rospy and
# NumPy from Debian, guardrl's source on its path, gymnasium from environment.lock, and no
# torch or stable-baselines3 (what the robot's computer needs; tests/test_ros.py checks it).
# Idempotent. Usage: bash scripts/setup-ros.sh            (as root, or with sudo on PATH)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV_ROS:-.venv-ros}
pkgs=(ros-core python3-rospy python3-rosbag python3-geometry-msgs python3-nav-msgs python3-std-msgs
      python3-numpy python3-yaml python3-venv)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
[ -x "$VENV/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$VENV"
pins=()
for name in gymnasium cloudpickle farama-notifications typing_extensions; do
  pins+=("$(grep -iE "^${name}==" environment.lock)")
done
"$VENV/bin/python" -m pip install --disable-pip-version-check -q --no-deps "${pins[@]}"
site=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$PWD/src" > "$site/guardrl-src.pth"
"$VENV/bin/python" -c 'import rospy, rosbag, guardrl.onboard; import importlib.util as u; assert u.find_spec("torch") is None, "torch must not be in the robot env"'
