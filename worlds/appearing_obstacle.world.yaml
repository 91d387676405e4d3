# A 12 m hall. A 0.3 m disc appears on the straight path when the robot comes within
# 2.5 m of it: the lidar sees it, A* replans round it, the barrier holds meanwhile.
description: a disc appears on the path when the robot is 2.5 m from it
map: appearing_obstacle.yaml
start: [1.0, 2.0, 0.0]
goal: [11.0, 2.0, 0.0]
obstacles:
  - {radius: 0.30, waypoints: [[6.0, 2.0]], appear_within_m: 2.5}
