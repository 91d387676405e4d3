# A 3 m wide corridor with three baffles on alternating sides (1.2 m gaps).
description: 14 m corridor with a three-baffle slalom
map: corridor_slalom.yaml
start: [1.0, 1.5, 0.0]
goal: [13.0, 1.5, 0.0]
obstacles: []
