"""
The global planner, a_star_node's core; numpy/scipy/numba, no ROS.

- ``costmap``: the occupancy grid, inflation and the cost layers; ``LiveCostmap``, the same
  with live points, updated in place round the cells that changed.
- ``a_star``: the A* search (coarse to fine for long plans) and the path pipeline
  (``plan_path``).
- ``cost_to_go``: a goal's cost-to-go on the map, the heuristic of replans to that goal.
- ``replanner``: when to replan or skip (goal, map, live obstacles, people).
- ``plan_loop``: the replanner on a planning thread of its own, fed the newest inputs.
- ``a_star_node_config``: a_star_node's parameters (``AStarNodeConfig``) and its
  parameter groups.
"""
