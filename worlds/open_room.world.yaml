# An empty 8 m x 6 m room: the smoke-test world (the e2e test and the default demo).
description: empty 8 m x 6 m room, one slow mover far from the diagonal
map: open_room.yaml
start: [1.0, 1.0, 0.0]     # x, y, yaw in the map frame
goal: [7.0, 5.0, 0.0]
obstacles:
  - {radius: 0.20, waypoints: [[1.0, 5.0], [3.0, 5.0]], speed: 0.20}
