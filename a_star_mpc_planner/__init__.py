"""A* global planner plus MPC (contouring or tracking) for a holonomic robot."""
