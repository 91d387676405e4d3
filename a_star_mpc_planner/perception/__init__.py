"""
Moving obstacles (people): their tracks and mpc_node's behaviour among them; no ROS.

- ``moving_obstacles``: clustering and Kalman tracks of moving obstacle points, and their
  predictions per horizon stage.
- ``yielding``: the tracks' predictions for the solve, and YIELD (wait or step aside).
"""
