#!/usr/bin/env bash
# The README's main command: set up, build, and run the closed-loop demo
# (sim_node + a_star_node + mpc_node over DDS on localhost; see docs/SIMULATOR.md).
# Arguments go to the demo, e.g.:  bash scripts/run_demo.sh --world office --mode tracking
# Writes demo_output/ in the repository root; exits non-zero if the goal is not reached
# or the robot collided.
set -euo pipefail
. "$(dirname "$0")/env.sh"
build_ws
cd "$REPO_ROOT"
exec "$INSTALL/a_star_mpc_planner/lib/a_star_mpc_planner/demo" "$@"
