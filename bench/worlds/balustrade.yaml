# balustrade — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# A free-standing frameless glass screen across an open floor (a balustrade or a screen in an atrium),
# met square on.
#
# Dimensions (typical building figures, chosen before any run, not tuned to any map):
# - A floor 12 m x 10 m, painted walls; a pillar 0.4 m square at (2, 8).
# - A 6 m screen of 12 mm glass (three 2 m panes butt-joined: one segment), bare edges, at y = 5 from
#   x = 3 to 9.
# - Start 3 m south of the screen's middle facing it; destination 3 m north of it: round either end.
version: 1
name: balustrade
description: "12 x 10 m floor, a 6 m frameless glass screen met head-on"
walls:
  - name: floor
    points: [[0.0, 0.0], [12.0, 0.0], [12.0, 10.0], [0.0, 10.0]]
    closed: true
segments:
  - {name: screen, from: [3.0, 5.0], to: [9.0, 5.0], material: glass, thickness: 0.012}
posts:
  - {name: pillar, center: [2.0, 8.0], size: [0.4, 0.4]}
start: {x: 6.0, y: 2.0, theta_deg: 90}
goals:
  destination: {x: 6.0, y: 8.0, theta_deg: 90}
