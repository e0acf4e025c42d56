# pods — written after the mapper, to try it on a building it was not made on (bench/bench_missions.py).
# An open-plan office with two glass meeting pods side by side; the way runs between them, met at 45°.
#
# Dimensions (typical office-fitting figures, chosen before any run, not tuned to any map):
# - A floor 12 m x 8 m, painted walls (default remission).
# - Two pods 2.4 m x 2.0 m, all four sides frameless 10 mm glass, butt-joined at the corners, their
#   doors shut (a closed glass door is glass): x 3.0-5.4 and 6.5-8.9, y 3.0-5.0, a 1.1 m passage between.
# - Start south-west of the pods facing north-east; destination north-east of them: the shortest
#   way is the passage, entered and left at a slant past the pods' bare glass corners.
version: 1
name: pods
description: "12 x 8 m office, two frameless glass meeting pods 1.1 m apart, passed between at 45°"
walls:
  - name: floor
    points: [[0.0, 0.0], [12.0, 0.0], [12.0, 8.0], [0.0, 8.0]]
    closed: true
segments:
  - {name: pod1_s, from: [3.0, 3.0], to: [5.4, 3.0], material: glass, thickness: 0.010}
  - {name: pod1_e, from: [5.4, 3.0], to: [5.4, 5.0], material: glass, thickness: 0.010}
  - {name: pod1_n, from: [5.4, 5.0], to: [3.0, 5.0], material: glass, thickness: 0.010}
  - {name: pod1_w, from: [3.0, 5.0], to: [3.0, 3.0], material: glass, thickness: 0.010}
  - {name: pod2_s, from: [6.5, 3.0], to: [8.9, 3.0], material: glass, thickness: 0.010}
  - {name: pod2_e, from: [8.9, 3.0], to: [8.9, 5.0], material: glass, thickness: 0.010}
  - {name: pod2_n, from: [8.9, 5.0], to: [6.5, 5.0], material: glass, thickness: 0.010}
  - {name: pod2_w, from: [6.5, 5.0], to: [6.5, 3.0], material: glass, thickness: 0.010}
start: {x: 3.0, y: 1.2, theta_deg: 45}
goals:
  destination: {x: 8.5, y: 6.8, theta_deg: 45}
