#!/usr/bin/env bash
# The whole test suite on a fresh machine: set up, build, colcon test, results.
# Exits non-zero on any failure, and when no test ran at all.
set -euo pipefail
. "$(dirname "$0")/env.sh"
build_ws
rm -rf "$WS/build/a_star_mpc_planner/pytest.xml" "$WS/log/latest_test"
extra=()
if [ "$#" -gt 0 ]; then extra=(--pytest-args "$@"); fi
rc=0
ws_colcon test --return-code-on-test-failure --event-handlers console_direct+ "${extra[@]}" \
  || rc=$?
ws_colcon test-result --verbose | tee "$WS/test-result.txt" || true
[ "$rc" -eq 0 ] || { echo "ERROR: colcon test failed (exit $rc)" >&2; exit "$rc"; }
total=$(sed -n 's/^Summary: \([0-9]*\) tests.*/\1/p' "$WS/test-result.txt")
if [ -z "$total" ] || [ "$total" -eq 0 ]; then
  echo "ERROR: colcon ran 0 tests" >&2
  exit 1
fi
