# A 3 m wide corridor. A person (0.25 m disc) walks down its middle towards the robot at
# 0.7 m/s; it turns at the far end, 16 s later, by then well behind the robot.
description: a person walks head-on down a corridor at 0.7 m/s
map: person_head_on.yaml
start: [1.0, 1.5, 0.0]
goal: [11.0, 1.5, 0.0]
obstacles:
  - {radius: 0.25, waypoints: [[11.5, 1.5], [0.3, 1.5]], speed: 0.7}
