"""
mpc_node's core: the navigator around the MPC controllers; no ROS.

- ``navigator``: the state machine of one control cycle; ``navigator_inputs`` its inputs
  (odometry, path, goal, obstacle points, e-stop); ``cycle_output`` what a cycle decides.
- ``mpc_node_config``: mpc_node's parameters; ``diagnostic_values`` the diagnostics' values.
- ``controller_bank``: the MPC controllers by mode, built once, configs queued.
- ``safety``: the command clamp, soft-hold, the adaptive vx_max, solve-time stats and the
  cycle watchdog; ``progress``: the progress checker and the stall monitor.
- ``obstacle_sources``: obstacle points per source (frames, z band, age).
- ``odom_delay``: odometry delay compensation (lag-model rollout).
- ``mpc``: the MPC controllers themselves (MPCC and tracking MPC) and their solvers.
"""
