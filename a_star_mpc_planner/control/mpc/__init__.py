"""
The MPC controllers (MPCC and the tracking MPC) and their shared parts; numpy + casadi, no ROS.

- ``lag_model``: the robot model (docs/MPCC.md section 2); ``path_fit``: the path
  polynomial p(theta) and e_c, e_l; ``obstacles``: the barrier B(d) and obstacle slots.
- ``ocp``: the OCP as data (OcpDefinition, OcpInstance, OcpSolution, ParamLayout).
- ``config``: the fields both controllers share (``mpc_*``); ``guesses``: the held and
  cold initial guesses; ``base``: the shared OCP
  parts, warm start and result; ``mpcc`` and ``tracking``: the two controllers.
- ``registry``: the only module that knows both (mode -> config, controller, ROS prefix).
- ``precompile``: build the jit / acados solvers into the cache (``build_ws``).
- ``backends``: the solvers behind one interface.
"""
