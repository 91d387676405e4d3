"""
The ROS layer: the only subpackage that imports rclpy, message packages, ament_index or tf2.

- ``mpc_node``, ``a_star_node``, ``sim_node``: thin nodes around the cores;
  ``lifecycle_nodes`` (``mpc_lifecycle_node``, ``a_star_lifecycle_node``): their managed
  versions; ``node_main``: every node's ``main()``; ``demo``: the closed-loop demo's
  process supervisor.
- ``messages``: messages <-> numpy; ``qos``: the QoS profiles; ``parameter_registry``: the
  one place nodes declare parameters; ``diagnostics_publisher``: a node's status on its own
  topic and on /diagnostics; ``markers``: mpc_node's RViz markers; ``transforms``: tf2.
- ``estop_publishers``: which publisher sent an e-stop message (gid, or the ROS graph).
- ``share``: the installed files (config, worlds) through the ament index.
- ``node_process``: a node as a child process; ``domains``: ROS domains held while in use.

Only ``sim_node`` and ``demo`` use the simulator; the robot's nodes never import it.
"""
