"""
Simulation and evaluation without ROS: the plant, the worlds and the closed loop.

- ``simulator``: the holonomic robot with actuator lag, scans and moving discs.
- ``worlds``: map_server maps and world files (start, goal, obstacles), built-in worlds.
- ``crowd_worlds``: seeded crowds of people as timed tracks; ``pedestrian_tracks``:
  recorded pedestrian tracks (ETH/UCY text) to a world file.
- ``crowd_metrics``: what the crowd benchmarks measure from a run.
- ``sim_node_config``: sim_node's parameters.
- ``time_optimal``: T*, the free-final-time OCP along a path (the time-optimality certificate).
- ``closed_loop``: a controller in closed loop on its own plant model (tests, benchmarks).
- ``random_scenes``: seeded random obstacle and people scenes (tests, benchmarks).

Only sim_node and the demo in the ROS layer use it; the robot's nodes never do.
"""
