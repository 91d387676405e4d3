"""
The OCP solvers, behind one declared interface; no ROS.

- ``interface``: ``OcpSolver`` (a typing.Protocol), ``SolverBase`` (the one retry ladder,
  which every backend derives from) and the backend names.
- ``factory``: ``build_ocp_solver``, the config's backend to a built solver.
- ``casadi_nlp``: Fatrop and IPOPT through casadi (jit cache).
- ``acados_build`` and ``acados_solver``: acados SQP-RTI plus the SQP safety net
  (generated, compiled and cached; ``acados_shim.c`` is its batch I/O).
"""
