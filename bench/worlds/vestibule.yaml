# vestibule — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# An entrance lobby's draught lobby: two glass screens, their openings offset, so the way in is an S.
#
# Dimensions (typical building figures, chosen before any run, not tuned to any map):
# - A lobby 10 m x 8 m, painted walls (default remission).
# - Outer screen at y = 3, inner screen at y = 5 (2 m apart, as a draught lobby's depth), 12 mm
#   toughened glass, frameless and butt-joined (one segment per run of glass), bare edges at the openings.
# - Each screen has one 1.0 m opening (an automatic sliding door standing open): the outer's at
#   x = 1.0-2.0, the inner's at x = 7.5-8.5.
# - Start 1.8 m south of the outer screen facing it; destination 1.8 m north of the inner one. The
#   straight line crosses both screens square on.
version: 1
name: vestibule
description: "10 x 8 m lobby, two frameless glass screens 2 m apart with offset 1 m openings"
walls:
  - name: lobby
    points: [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]
    closed: true
segments:
  - {name: outer_w, from: [0.0, 3.0], to: [1.0, 3.0], material: glass, thickness: 0.012}
  - {name: outer_e, from: [2.0, 3.0], to: [10.0, 3.0], material: glass, thickness: 0.012}
  - {name: inner_w, from: [0.0, 5.0], to: [7.5, 5.0], material: glass, thickness: 0.012}
  - {name: inner_e, from: [8.5, 5.0], to: [10.0, 5.0], material: glass, thickness: 0.012}
start: {x: 5.0, y: 1.2, theta_deg: 90}
goals:
  destination: {x: 5.0, y: 6.8, theta_deg: 90}
