# A robot standing at a doorway, 0.17 m before the door's line and 0.15 m beside its middle towards
# the north jamb, facing 33° south of east: near where glass_room's door held a P3-DX that then
# turned on the spot towards a waypoint behind it and swung its rear-left corner into the jamb
# (0.14 m and 0.115 m there). The goal is behind it, south-west: the short turn towards it sweeps
# that corner through the jamb, from here and from the first 9 cm ahead.
version: 1
name: jamb
description: "a robot beside a door's jamb, its goal behind it"
walls:
  - name: room
    points: [[0.0, 0.0], [7.0, 0.0], [7.0, 6.0], [0.0, 6.0]]
    closed: true
segments:
  - {from: [4.5, 0.0], to: [4.5, 3.35], name: wall_south}
  - {from: [4.5, 4.25], to: [4.5, 6.0], name: wall_north}
posts:
  - {name: jamb_south, center: [4.5, 3.375], size: [0.05, 0.05]}
  - {name: jamb_north, center: [4.5, 4.225], size: [0.05, 0.05]}
start: {x: 4.33, y: 3.95, theta_deg: -33.1}
goals:
  destination: {x: 3.0, y: 2.0, theta_deg: 0}
