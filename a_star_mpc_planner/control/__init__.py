"""
mpc_node's core: what the robot does, around the MPC controllers; no ROS.

- ``navigator``: the state machine of one control cycle; ``navigator_inputs`` its inputs
  (odometry, path, goal, obstacle points, e-stop); ``cycle_output`` what a cycle decides.
- ``mpc_node_config``: mpc_node's parameters; ``diagnostic_values`` the diagnostics' values.
- ``stops``: the stop latch: the e-stop sources (per-publisher latches, heartbeats), the
  stop generation.
- ``controller_bank``: the MPC controllers by mode, built once, configs queued.
- ``yielding``: YIELD, waiting or stepping aside when a person's predicted crossing cannot
  be passed safely; ``wait_spots`` where it waits.
- ``collision_monitor``: the last check of every command against the obstacle points and
  the people's discs.
- ``safety``: the command clamp, soft-hold and the adaptive vx_max; ``monitors``: the
  solve-time stats and the cycle watchdog; ``progress``: the progress checker and the
  stall monitor.
- ``obstacle_sources``: obstacle points per source (frames, z band, age);
  ``static_map_worker``: the static map's mask, built off the control thread.
- ``odom_delay``: odometry delay compensation (lag-model rollout).
- ``mpc``: the MPC controllers themselves (MPCC and tracking MPC) and their solvers.

The people's tracks and predictions it reads are in ``perception``.
"""
