# A pane across the robot's way, 0.45 m ahead of the start: nearer than D_min (0.5 m), so the paper's
# mapper never sees it there, and the robot's approach to it is never at normal incidence from farther
# away. The way round is at either end (1.0 m to the north and south walls).
version: 1
name: glass_door
description: "a clean pane across the way, first seen closer than D_min"
walls:
  - name: room
    points: [[0.0, 0.0], [4.5, 0.0], [4.5, 4.2], [0.0, 4.2]]
    closed: true
segments:
  - {from: [1.5, 1.0], to: [1.5, 3.2], material: glass, thickness: 0.005}
start: {x: 1.05, y: 2.10, theta_deg: 0}
goals:
  destination: {x: 2.50, y: 2.10, theta_deg: 0}
