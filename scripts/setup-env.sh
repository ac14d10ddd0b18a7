#!/usr/bin/env bash
# Create .venv from environment.lock (exact pins) and install guardrl into it, editable.
# Idempotent: it reinstalls only when environment.lock or pyproject.toml changed.
# Usage: bash scripts/setup-env.sh            (PYTHON=python3.11 by default; VENV=.venv)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
VENV=${VENV:-.venv}
stamp="$VENV/.guardrl-lock.sha256"
want=$(cat environment.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
"$PYTHON" -c 'import sys; assert sys.version_info[:2] == (3, 11), f"guardrl pins Python 3.11, {sys.executable} is {sys.version.split()[0]}"'
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
pip=("$VENV/bin/python" -m pip --disable-pip-version-check)
# The CPU build of torch first, so that nothing in the lock can pull a CUDA one. It comes from
# a local wheel or index where pip is configured with one, else from PyTorch's CPU index.
torch_pin=$(grep -E '^torch==' environment.lock)
if ! "${pip[@]}" install --no-deps "$torch_pin"; then
  "${pip[@]}" install --no-deps --index-url https://download.pytorch.org/whl/cpu "$torch_pin"
fi
"${pip[@]}" install -r environment.lock
"${pip[@]}" install --no-deps --no-build-isolation -e .
"$VENV/bin/python" -c 'import torch, guardrl; assert not torch.version.cuda, "a CUDA torch was installed"'
echo "$want" > "$stamp"
