"""
What mpc_node sees of the moving obstacles (people): tracks and predictions; no ROS.

- ``moving_obstacles``: clustering and Kalman tracks of moving obstacle points, the static
  map's mask, and the tracks' predictions per horizon stage.
- ``people``: the tracks of each obstacle source and their predictions for the solve.

What the robot does among them (YIELD) is in ``control.yielding``.
"""
