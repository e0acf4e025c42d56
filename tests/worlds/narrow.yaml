# A dead-end corridor 0.80 m wide. The robot that stands in it, facing the dead end, is a long one
# (tests/test_daemon_e2e.py gives it a footprint 0.80 m long and 0.38 m wide, turning about its
# middle: its corners sweep a circle 0.88 m across), so it cannot turn round here; its goal is
# behind it, out in the room, and the follower never backs out.
version: 1
name: narrow
description: "a dead-end corridor too narrow for a long robot to turn round in, the goal behind it"
walls:
  - name: room
    points: [[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0]]
    closed: true
segments:
  - {from: [3.0, 1.6], to: [5.0, 1.6], name: corridor_south}
  - {from: [3.0, 2.4], to: [5.0, 2.4], name: corridor_north}
  - {from: [5.0, 1.6], to: [5.0, 2.4], name: dead_end}
start: {x: 4.4, y: 2.0, theta_deg: 0}
goals:
  destination: {x: 1.0, y: 2.0, theta_deg: 0}
