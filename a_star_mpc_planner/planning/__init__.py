"""
The global planner, a_star_node's core; numpy/scipy/numba, no ROS.

- ``costmap``: the occupancy grid, inflation and the cost layers.
- ``a_star``: the A* search and the path pipeline (``plan_path``).
- ``replanner``: when to replan (goal, map, live obstacles) and ``AStarNodeConfig``.
"""
