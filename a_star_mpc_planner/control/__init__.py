"""
mpc_node's core: the control cycle around the MPC controllers; no ROS.

The cycle is a pipeline (``navigator``): choose the state, one command source, then the
filters in order.

- ``navigator``: one control cycle, and the threading model; ``navigator_inputs`` its
  inputs (odometry, path, goal, obstacle points); ``cycle_output`` what a cycle decides.
- ``states``: the first stage, the state chosen from the inputs.
- ``command_sources``: one per state that moves the robot: the MPC, YIELD, the in-place
  alignment; ``yielding``: YIELD, waiting or stepping aside when a person's predicted
  crossing cannot be passed safely; ``wait_spots`` where it waits.
- ``filters``: soft-hold, the clamp with the adaptive vx_max, the collision monitor, the
  e-stop, in that order; ``collision_monitor``: the independent check of every command
  against the obstacle points and the people's discs.
- ``stops``: the e-stop sources (latched each on its own, heartbeats) and the stop
  generation, under their own lock.
- ``cycle_timing``: the solve-time stats and the cycle watchdog; ``progress``: the
  progress checker and the stall detector (NO_PROGRESS).
- ``mpc_node_config``: mpc_node's parameters, one group per stage; ``diagnostic_values``
  the diagnostics' values; ``controller_bank``: the MPC controllers by mode, built once,
  configs queued.
- ``obstacle_sources``: obstacle points per source (frames, z band, age);
  ``static_map_worker``: the static map's mask, built off the control thread.
- ``odom_delay``: odometry delay compensation (lag-model rollout).
- ``mpc``: the MPC controllers themselves (MPCC and tracking MPC) and their solvers.

The people's tracks and predictions it reads are in ``perception``.
"""
