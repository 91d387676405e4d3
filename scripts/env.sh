# Sourced by the other scripts: creates/reuses .venv, installs the pinned
# requirements once (re-installs only when requirements/constraints change),
# and exports the ROS environment. Safe to source twice.
# shellcheck shell=bash
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The repository is the package; colcon's build/, install/ and log/ go to an ignored
# dot-folder so that nothing (the linters, pytest) ever sees them in the package tree.
WS="$REPO_ROOT/.colcon"
INSTALL="$WS/install"
VENV="${A_STAR_MPC_VENV:-$REPO_ROOT/.venv}"
PYTHON="${PYTHON:-python3}"

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating virtual environment $VENV"
  "$PYTHON" -m venv "$VENV"
fi
# shellcheck disable=SC1091
. "$VENV/bin/activate"

stamp="$VENV/.requirements.sha256"
want="$(cat "$REPO_ROOT/requirements.txt" "$REPO_ROOT/constraints.txt" | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[setup] installing pinned requirements (one-off, ~1 min)"
  if ! python -m pip install --disable-pip-version-check \
      -r "$REPO_ROOT/requirements.txt" -c "$REPO_ROOT/constraints.txt" >"$VENV/pip-install.log" 2>&1; then
    grep -v "is ignored: it is neither" "$VENV/pip-install.log" | tail -n 40 >&2
    echo "[setup] pip install failed (full log: $VENV/pip-install.log)" >&2
    return 1 2>/dev/null || exit 1
  fi
  # comma-deps-acados vendors a slim casadi into site-packages/casadi, over (or under) the
  # real one, depending on pip's install order: re-install the pinned casadi last so that
  # it always wins (its files replace the vendored ones; acados needs only casadi's API).
  casadi_pin="$(grep -E '^casadi==' "$REPO_ROOT/requirements.txt")"
  if ! python -m pip install --disable-pip-version-check --force-reinstall --no-deps \
      "$casadi_pin" >>"$VENV/pip-install.log" 2>&1; then
    tail -n 20 "$VENV/pip-install.log" >&2
    echo "[setup] pip install $casadi_pin failed (full log: $VENV/pip-install.log)" >&2
    return 1 2>/dev/null || exit 1
  fi
  echo "$want" > "$stamp"
fi

# ROS 2 from PyPI wheels: the share directories of pip-installed packages live in the venv.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONUNBUFFERED=1

# colcon on this repository with the build, install and log bases in $WS.
ws_colcon() {
  local verb="$1"; shift
  local where=(--build-base "$WS/build" --install-base "$INSTALL" --paths "$REPO_ROOT")
  [ "$verb" = test-result ] && where=(--test-result-base "$WS/build")
  (cd "$REPO_ROOT" && colcon --log-base "$WS/log" "$verb" "${where[@]}" "$@")
}

build_ws() {
  mkdir -p "$WS"
  ws_colcon build --symlink-install --event-handlers console_cohesion- \
      >/dev/null 2>"$WS/build.err" || { cat "$WS/build.err"; return 1; }
  # install/setup.bash is not 'set -u' safe
  set +u
  # shellcheck disable=SC1091
  . "$INSTALL/setup.bash"
  set -u
  # Compile the controllers' jit solvers for the default params into the on-disk cache, so
  # mpc_jit 'auto' finds them: once per machine (~1-2 min), then a 1-2 s no-op. A failure
  # (no C compiler, ...) only warns: 'auto' then runs the non-jit solvers.
  local share="$INSTALL/a_star_mpc_planner/share/a_star_mpc_planner" out
  if out="$(python -m a_star_mpc_planner.control.mpc.precompile \
      --params-file "$share/config/planner_params_default.yaml" 2>&1)"; then
    echo "[setup] ${out##*$'\n'}"
  else
    echo "[setup] warning: jit precompile failed, controllers will run without jit:" \
      "$(printf '%s' "$out" | tail -n 1)" >&2
  fi
}
