#!/usr/bin/env bash
# Installs Google Research Football (gfootball 2.10.2) into the project's venv.
# Idempotent: a venv that already imports gfootball is left alone; the built wheel is kept in
# $URI_WHEELS (default ~/.cache/uri/wheels) so a second setup on the same machine skips the 7-12 minute C++ compile.
# Usage: envs/football/setup_grf.sh [PYTHON]   (run from the repository root)
set -euo pipefail
PY=${1:-.venv/bin/python}
# The engine's build script calls `python3` from PATH, so the venv must be the active one.
VENV_BIN=$(cd "$(dirname "$PY")" && pwd)
export PATH="$VENV_BIN:$PATH" VIRTUAL_ENV="$(dirname "$VENV_BIN")"
WHEELS=${URI_WHEELS:-$HOME/.cache/uri/wheels}
VERSION=2.10.2
PKGS="cmake build-essential pkg-config libgl1-mesa-dev libegl-dev libsdl2-dev libsdl2-image-dev
libsdl2-ttf-dev libsdl2-gfx-dev libboost-thread-dev libboost-system-dev libboost-filesystem-dev
libboost-python-dev"

if "$PY" -c "import gfootball.env.football_env" 2>/dev/null; then
  echo "setup-football: gfootball already installed"; exit 0
fi

missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup-football: installing Debian packages:$missing"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $missing
fi

"$PY" -m pip install -q -c constraints.txt psutil six wheel setuptools
mkdir -p "$WHEELS"
if ! ls "$WHEELS"/gfootball-$VERSION-*.whl >/dev/null 2>&1; then
  echo "setup-football: building gfootball $VERSION from its sdist (7-12 minutes)"
  start=$(date +%s)
  "$PY" -m pip wheel -q --no-build-isolation --no-deps --no-binary gfootball -c constraints.txt \
    -w "$WHEELS" gfootball==$VERSION
  echo "setup-football: built in $(( $(date +%s) - start )) s"
fi
"$PY" -m pip install -q -c constraints.txt --find-links "$WHEELS" gfootball==$VERSION
"$PY" -c "import gfootball.env.football_env" && echo "setup-football: gfootball $VERSION ready"
