# The goal is behind a 7.5 m wall: drive out, turn round its end, come back.
description: hairpin round the end of a 7.5 m wall
map: u_turn.yaml
start: [1.5, 1.5, 0.0]
goal: [1.5, 4.5, 3.141592653589793]
obstacles: []
