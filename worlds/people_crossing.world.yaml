# A 12 m hall. Two people (0.25 m discs) walk across the robot's line at 0.8 m/s, timed so
# that each one crosses about when the robot gets there (A at x = 4.5 after 7.5 s, going up;
# B at x = 7.5 after 16 s, going down), then walk on along the top of the hall.
description: two people cross the robot's path at 0.8 m/s
map: people_crossing.yaml
start: [1.0, 3.0, 0.0]
goal: [11.0, 3.0, 0.0]
obstacles:
  - {radius: 0.25, waypoints: [[1.0, 0.5], [4.5, 0.5], [4.5, 5.5], [11.5, 5.5]], speed: 0.8}
  - {radius: 0.25, waypoints: [[7.5, 0.5], [7.5, 5.5], [4.9, 5.5]], speed: 0.8}
