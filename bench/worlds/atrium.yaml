# atrium — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# A hall with a free-standing octagonal glass enclosure in its middle (a lift lobby or a glass
# stairwell), straight across the way: its faces meet the laser at every angle, none square to the walls
# but two.
#
# Dimensions (typical building figures, chosen before any run, not tuned to any map):
# - A hall 12 m x 10 m, painted walls (default remission).
# - The enclosure: a regular octagon 3.2 m across its corners, centred at (6, 5), eight faces of 12 mm
#   toughened glass 1.22 m wide, frameless and butt-joined at the corners (silicone joints, no posts).
# - Start 3 m west of it facing east; destination 3 m east of it: round either side.
version: 1
name: atrium
description: "12 x 10 m hall, a frameless octagonal glass enclosure 3.2 m across in the way"
walls:
  - name: hall
    points: [[0.0, 0.0], [12.0, 0.0], [12.0, 10.0], [0.0, 10.0]]
    closed: true
segments:
  - {name: face1, from: [7.478, 5.612], to: [6.612, 6.478], material: glass, thickness: 0.012}
  - {name: face2, from: [6.612, 6.478], to: [5.388, 6.478], material: glass, thickness: 0.012}
  - {name: face3, from: [5.388, 6.478], to: [4.522, 5.612], material: glass, thickness: 0.012}
  - {name: face4, from: [4.522, 5.612], to: [4.522, 4.388], material: glass, thickness: 0.012}
  - {name: face5, from: [4.522, 4.388], to: [5.388, 3.522], material: glass, thickness: 0.012}
  - {name: face6, from: [5.388, 3.522], to: [6.612, 3.522], material: glass, thickness: 0.012}
  - {name: face7, from: [6.612, 3.522], to: [7.478, 4.388], material: glass, thickness: 0.012}
  - {name: face8, from: [7.478, 4.388], to: [7.478, 5.612], material: glass, thickness: 0.012}
start: {x: 1.5, y: 5.0, theta_deg: 0}
goals:
  destination: {x: 10.5, y: 5.0, theta_deg: 0}
