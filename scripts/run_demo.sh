#!/usr/bin/env bash
# The README's main command: set up, build, and run the closed-loop demo.
# (Until the demo lands this starts mpc_node, which reports that it waits for inputs.)
set -euo pipefail
. "$(dirname "$0")/env.sh"
build_ws
PKG_SHARE="$WS/install/a_star_mpc_planner/share/a_star_mpc_planner"
exec "$WS/install/a_star_mpc_planner/lib/a_star_mpc_planner/mpc_node" \
  --ros-args --params-file "$PKG_SHARE/config/planner_params_default.yaml"
