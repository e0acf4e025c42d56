# office_front — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# A corridor along a row of offices fronted by glass between aluminium mullions, one office's door open.
#
# Dimensions (typical building figures, chosen before any run, not tuned to any map):
# - Corridor 2.0 m wide (y 0-2), 14.4 m long, painted walls.
# - The fronts at y = 2: 12 mm glass in 1.2 m panes between 50 x 100 mm mullions (glass_walls);
#   offices 4 m deep with painted partitions every 4.8 m, meeting the front at a mullion.
# - The second office's 0.9 m door opening at x = 6.0-6.9, between two 50 x 100 mm jambs (its
#   frameless leaf stands open against the inside of the front, out of the way); a desk inside.
# - Start at the corridor's west end; destination inside the second office, 2 m in from the door.
version: 1
name: office_front
description: "2 m corridor along glass office fronts with mullions, one 0.9 m door open"
walls:
  - name: outline
    points: [[0.0, 0.0], [14.4, 0.0], [14.4, 6.0], [0.0, 6.0]]
    closed: true
  - {name: part1, points: [[4.8, 2.05], [4.8, 6.0]]}
  - {name: part2, points: [[9.6, 2.05], [9.6, 6.0]]}
glass_walls:
  - {from: [0.0, 2.0], to: [4.8, 2.0], panes: 4, thickness: 0.012, post: [0.05, 0.1]}
  - {from: [4.8, 2.0], to: [6.0, 2.0], panes: 1, thickness: 0.012, post: [0.05, 0.1]}
  - {from: [6.9, 2.0], to: [9.6, 2.0], panes: 2, thickness: 0.012, post: [0.05, 0.1]}
  - {from: [9.6, 2.0], to: [14.4, 2.0], panes: 4, thickness: 0.012, post: [0.05, 0.1]}
posts:
  - {name: jamb_w, center: [6.0, 2.0], size: [0.05, 0.1]}
  - {name: jamb_e, center: [6.9, 2.0], size: [0.05, 0.1]}
  - {name: desk, center: [8.0, 5.2], size: [1.4, 0.7]}
start: {x: 0.8, y: 1.0, theta_deg: 0}
goals:
  destination: {x: 6.5, y: 4.0, theta_deg: 90}
