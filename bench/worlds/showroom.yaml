# showroom — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# A shop floor: a free-standing glass display case in the way, and a glass partition askew to the walls.
#
# Dimensions (typical shop-fitting figures, chosen before any run, not tuned to any map):
# - A room 10 m x 10 m, painted walls (default remission).
# - A display case 1.2 m x 0.8 m, all four sides frameless 10 mm glass, on a plinth below the scan
#   plane; centred at (5.0, 3.0), 2.2 m ahead of the start.
# - A partition of frameless 12 mm glass at 15° to the south wall, from the west wall at y = 5.0 to
#   the east wall at y = 7.68, with one 0.9 m opening (a door standing open) 6.5-7.4 m along it.
# - Start facing north at (5.0, 0.8); destination north of the partition at (3.0, 8.8): the straight
#   line passes the case's west edge and crosses the partition 4 m west of its opening.
version: 1
name: showroom
description: "10 x 10 m shop floor, a free-standing glass display case and a glass partition at 15° with a 0.9 m opening"
walls:
  - name: floor
    points: [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
    closed: true
segments:
  - {name: case_s, from: [4.4, 2.6], to: [5.6, 2.6], material: glass, thickness: 0.010}
  - {name: case_e, from: [5.6, 2.6], to: [5.6, 3.4], material: glass, thickness: 0.010}
  - {name: case_n, from: [5.6, 3.4], to: [4.4, 3.4], material: glass, thickness: 0.010}
  - {name: case_w, from: [4.4, 3.4], to: [4.4, 2.6], material: glass, thickness: 0.010}
  - {name: partition_w, from: [0.0, 5.0], to: [6.279, 6.682], material: glass, thickness: 0.012}
  - {name: partition_e, from: [7.148, 6.915], to: [10.0, 7.679], material: glass, thickness: 0.012}
start: {x: 5.0, y: 0.8, theta_deg: 90}
goals:
  destination: {x: 3.0, y: 8.8, theta_deg: 90}
