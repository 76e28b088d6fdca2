#!/usr/bin/env bash
# Idempotent set-up on a fresh machine: a venv in .venv with the pinned dependencies, the project's
# ament_python packages installed in it (editable) and built by colcon into ros2_ws/install with its
# interface package and the stand-ins the system lacks (so that lib/<pkg>/<exe> exists exactly as
# `ros2 run` expects it). A second run is fast.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py=${PYTHON:-python3}
packages=$(for f in src/*/package.xml; do basename "$(dirname "$f")"; done)
python_packages=$(for f in src/*/setup.py; do basename "$(dirname "$f")"; done)     # the rest: interfaces
[ -x .venv/bin/python ] || "$py" -m venv .venv
stamp=.venv/.dr-ugv-installed
want=$(cat requirements.txt src/*/setup.py src/*/setup.cfg src/*/package.xml | sha1sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  log=.venv/pip-install.log
  { .venv/bin/python -m pip install --upgrade pip &&
    .venv/bin/python -m pip install -r requirements.txt &&
    # the project's packages afresh, so that a console script that moved to another is not removed with the old
    { old=$(.venv/bin/python -m pip list --format freeze | grep -o '^dr[-_]ugv[-_][a-z_-]*' || true)
      [ -z "$old" ] || .venv/bin/python -m pip uninstall -y $old; } &&
    .venv/bin/python -m pip install --no-deps $(printf -- '-e src/%s ' $python_packages)
  } >"$log" 2>&1 || { tail -20 "$log" >&2; echo "setup: pip install failed (full log: $log)" >&2; exit 1; }
  echo "$want" > "$stamp"
fi
# The pip rosidl wheels' CMake files must name this interpreter's include folders before an interface builds.
.venv/bin/python scripts/setup_workspace.py fix-cmake
# The stand-in interface packages the system lacks (ros2_ws/stand_ins) build beside the project's.
stand_ins=$(.venv/bin/python scripts/setup_workspace.py stand-ins ros2_ws)
# colcon keeps ros2_ws/install in step with the sources. Its install is symlinked, so for a Python package
# only a new or removed file or a changed setup.py, setup.cfg or package.xml needs a build, for an interface
# package any change of its files: the stamp says whether one is due.
built=ros2_ws/install/.dr-ugv-built
sources=$({ find src ros2_ws/stand_ins -type f ! -path '*/__pycache__/*' ! -path '*.egg-info/*' | sort
            cat src/*/setup.py src/*/setup.cfg src/*/package.xml
            find ros2_ws/stand_ins src/*/msg src/*/action src/*/CMakeLists.txt -type f 2>/dev/null | sort | xargs -r cat
            echo "$stand_ins"; } | sha1sum | cut -d' ' -f1)
if [ "$(cat "$built" 2>/dev/null)" != "$sources" ]; then
  paths=("../src"); for p in $stand_ins; do paths+=("stand_ins/$p"); done
  mkdir -p ros2_ws/log
  (cd ros2_ws && AMENT_PREFIX_PATH="$root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" \
     COLCON_DEFAULTS_FILE="$PWD/colcon_defaults.yaml" ../.venv/bin/colcon --log-base log build \
     --base-paths "${paths[@]}" --cmake-args -DPython3_EXECUTABLE="$root/.venv/bin/python" -DBUILD_TESTING=OFF \
     >/dev/null 2>log/setup-build.err) \
    || { tail -20 ros2_ws/log/setup-build.err >&2; echo "setup: colcon build failed; see ros2_ws/log/latest_build" >&2
         exit 1; }
  echo "$sources" > "$built"
fi
# The venv finds the workspace's installs through the ament index, as `source install/setup.bash` would.
.venv/bin/python scripts/setup_workspace.py pth "$root/ros2_ws/install" $packages $stand_ins
