"""
What mpc_node sees of the moving obstacles (people): tracks and predictions; no ROS.

- ``static_mask``: which points lie on the static map's walls (never tracked).
- ``clustering``: connected groups of nearby points, their discs, occlusion.
- ``moving_obstacles``: Kalman tracks of the clusters, moving or not, and the tracks'
  predictions per horizon stage.
- ``people``: the tracks of each obstacle source and their predictions for the solve.

What the robot does among them (YIELD) is in ``control.yielding``.
"""
