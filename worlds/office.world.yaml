# Three rooms joined by 1.0 m doorways: the path must thread both.
description: three rooms joined by 1.0 m doorways
map: office.yaml
start: [1.5, 2.0, 0.0]
goal: [10.5, 6.0, 0.0]
obstacles: []
