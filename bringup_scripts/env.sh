# Source this file (`source bringup_scripts/env.sh`) to get a shell where `ros2 run hdd_controller_pkg rise_nn` works.
# On first use it creates the virtual environment, installs the pinned ROS 2 Jazzy wheels and the project's Python
# dependencies, repairs the wheels' cmake paths and builds the colcon workspace; later it only checks stamps.
# It must be sourced in the current shell (not through a pipe), because install/setup.bash sets variables here.

_hdd_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_hdd_venv="${HDD_VENV:-$_hdd_repo/.venv}"

_hdd_log() { printf '[hdd-setup] %s\n' "$*" >&2; }

_hdd_hash_of() {  # content hash of the given files (missing files hash as their name; not their paths, so that
  local f           # two clones sharing one HDD_VENV agree)
  for f in "$@"; do
    if [ -f "$f" ]; then sha256sum < "$f"; else echo "missing ${f#"$_hdd_repo"/}"; fi
  done | sha256sum | cut -d' ' -f1
}

_hdd_ensure_venv() {
  if [ ! -x "$_hdd_venv/bin/python" ]; then
    _hdd_log "creating virtual environment $_hdd_venv"
    "${HDD_PYTHON:-python3}" -m venv "$_hdd_venv" || return 1
  fi
  local want have
  want=$(_hdd_hash_of "$_hdd_repo/requirements/ros-jazzy.txt" "$_hdd_repo/requirements/project.txt" \
    "$_hdd_repo/requirements/dev.txt")
  have=$(cat "$_hdd_venv/.hdd-requirements" 2>/dev/null)
  if [ "$want" != "$have" ]; then
    _hdd_log "installing pinned requirements (first run: about a minute)"
    # Start from a clean re-exec state: the ROS wheels' .pth bootstrapper re-executes Python with its own
    # LD_LIBRARY_PATH and marks it done in the environment; another venv's marker would load the wrong librcl.
    # (pip's warnings about this machine's local index folders are noise: filter them, keep pip's exit code.)
    env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE -u LD_LIBRARY_PATH "$_hdd_venv/bin/python" -m pip install -q \
      --disable-pip-version-check -r "$_hdd_repo/requirements/ros-jazzy.txt" -r "$_hdd_repo/requirements/project.txt" \
      -r "$_hdd_repo/requirements/dev.txt" \
      2>&1 | grep -v 'is ignored: it is neither a file nor a directory' >&2
    [ "${PIPESTATUS[0]}" -eq 0 ] || { _hdd_log "pip install failed"; return 1; }
    _hdd_fix_cmake_paths || return 1
    echo "$want" > "$_hdd_venv/.hdd-requirements"
  fi
}

_hdd_fix_cmake_paths() {
  # The wheels' cmake export files name the wheel builder's Python and numpy include dirs; point them at ours.
  local py_inc np_inc
  py_inc=$(env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$_hdd_venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])') || return 1
  np_inc=$(env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$_hdd_venv/bin/python" -c 'import numpy; print(numpy.get_include())') || return 1
  grep -rlE '/opt/python/cp311-cp311/' "$_hdd_venv/share" --include='*.cmake' 2>/dev/null | while read -r f; do
    sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_inc#g" \
           -e "s#/opt/python/cp311-cp311/include/python3.11#$py_inc#g" "$f"
  done
  _hdd_log "cmake paths point at $py_inc and $np_inc"
}

_hdd_build_inputs() {  # files whose change needs a colcon build (Python sources are symlinked, so edits need none)
  (cd "$_hdd_repo" && find hdd_interfaces hdd_common hdd_plant_pkg hdd_controller_pkg hdd_tools \
     -path '*/__pycache__' -prune -o -type f \
     \( -name package.xml -o -name setup.py -o -name setup.cfg -o -name CMakeLists.txt -o -name '*.msg' \
        -o -name '*.srv' -o -name '*.action' -o -name __init__.py -o -path '*/resource/*' -o -path '*/config/*' \) -print | LC_ALL=C sort)
}

_hdd_ensure_build() {
  local ws="$_hdd_repo/ros2_ws" want have inputs
  inputs=$(_hdd_build_inputs)
  # The list of files matters too: a new module must be linked into the install space.
  want=$( (echo "$inputs"; cd "$_hdd_repo" && _hdd_hash_of $inputs) | sha256sum | cut -d' ' -f1)
  have=$(cat "$ws/install/.hdd-build" 2>/dev/null)
  [ "$want" = "$have" ] && [ -f "$ws/install/setup.bash" ] && return 0
  _hdd_log "colcon build of ros2_ws"
  ( cd "$ws" && env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE -u LD_LIBRARY_PATH \
      AMENT_PREFIX_PATH="$_hdd_venv" CMAKE_PREFIX_PATH="$_hdd_venv" PATH="$_hdd_venv/bin:$PATH" \
      "$_hdd_venv/bin/colcon" build --symlink-install --base-paths src --event-handlers console_cohesion- \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$_hdd_venv/bin/python" > "$ws/colcon-build.log" 2>&1 ) \
    || { _hdd_log "colcon build failed; last lines of ros2_ws/colcon-build.log:"; tail -n 30 "$ws/colcon-build.log" >&2; return 1; }
  echo "$want" > "$ws/install/.hdd-build"
}

_hdd_ensure_ros2_command() {
  # Our `ros2` (run, bag, param verbs) only where the real ros2cli is absent.
  local shim="$_hdd_venv/bin/ros2"
  if "$_hdd_venv/bin/python" -c 'import ros2cli' 2>/dev/null; then rm -f "$shim"; return 0; fi
  if ! grep -qs "hdd_tools.standins.ros2cli_lite" "$shim"; then
    printf '#!/bin/sh\nexec "%s" -m hdd_tools.standins.ros2cli_lite "$@"\n' "$_hdd_venv/bin/python" > "$shim"
    chmod +x "$shim"
  fi
}

_hdd_ensure_web() {
  # The live view's plot page needs uPlot from npm (hdd_tools/web/package-lock.json). Optional: without npm the
  # live view still streams to Foxglove, only the page is off. Stamp-checked, so it costs a hash when unchanged.
  local web="$_hdd_repo/hdd_tools/web" want
  want=$(_hdd_hash_of "$web/package-lock.json")
  [ "$want" = "$(cat "$web/node_modules/.hdd-stamp" 2>/dev/null)" ] && return 0
  if ! command -v npm >/dev/null 2>&1; then
    _hdd_log "npm not found: the live view's plot page is off (apt-get install npm; Foxglove works without it)"
    return 0
  fi
  _hdd_log "npm ci of the live view's page (hdd_tools/web)"
  if (cd "$web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null 2>&1); then
    echo "$want" > "$web/node_modules/.hdd-stamp"
  else
    _hdd_log "npm ci failed in $web: the live view's plot page is off (Foxglove works without it)"
  fi
  return 0
}

hdd_setup() {
  _hdd_ensure_venv && _hdd_ensure_build && _hdd_ensure_ros2_command && _hdd_ensure_web
}

if hdd_setup; then
  # shellcheck disable=SC1091
  source "$_hdd_venv/bin/activate"
  export AMENT_PREFIX_PATH="$_hdd_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  # shellcheck disable=SC1091
  source "$_hdd_repo/ros2_ws/install/setup.bash"
  export HDD_REPO="$_hdd_repo"
  # Keep discovery on this machine; each test picks its own ROS_DOMAIN_ID.
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  # numba compiles the per-sample kernels into __pycache__ on first use: do it here, once per change of their sources.
  _hdd_kernels=$(_hdd_hash_of "$_hdd_repo"/hdd_plant_pkg/hdd_plant_pkg/*.py "$_hdd_repo"/hdd_plant_pkg/hdd_plant_pkg/*/*.py \
    "$_hdd_repo"/hdd_controller_pkg/hdd_controller_pkg/*.py "$_hdd_repo"/hdd_common/hdd_common/*.py \
    "$_hdd_repo"/hdd_tools/hdd_tools/engine/*.py "$_hdd_repo/requirements/project.txt")
  # The stamp sits beside the caches it describes (in this clone), so that clones sharing one HDD_VENV do not
  # invalidate each other's kernels.
  if [ "$_hdd_kernels" != "$(cat "$_hdd_repo/ros2_ws/install/.hdd-kernels" 2>/dev/null)" ]; then
    # numba keys a cached kernel by its own source file only: a caller's cached machine code keeps the old body of
    # an edited callee in another file. So every cached kernel goes when any of their sources changes.
    find "$_hdd_repo"/hdd_common "$_hdd_repo"/hdd_plant_pkg "$_hdd_repo"/hdd_controller_pkg "$_hdd_repo"/hdd_tools \
      -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -delete 2>/dev/null
    "$_hdd_venv/bin/python" -m hdd_tools.engine.jit_warmup && echo "$_hdd_kernels" > "$_hdd_repo/ros2_ws/install/.hdd-kernels"
  fi
  unset _hdd_kernels
  HDD_ENV_OK=1
else
  _hdd_log "set-up failed"
  HDD_ENV_OK=0
fi
