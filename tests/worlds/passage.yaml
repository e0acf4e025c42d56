# A room split by a wall whose only opening is a 1 m long passage 0.60 m wide, the goal beyond it.
# A robot 0.70 m wide whose inscribed circle is its 0.15 m front (tests/test_daemon_e2e.py gives it
# that footprint) is planned through: the planner keeps the inscribed radius clear of the walls, and
# the stopping box, as wide as the robot, holds it at the entrance. It cannot pass.
version: 1
name: passage
description: "the only way on is a passage narrower than a wide robot"
walls:
  - name: room
    points: [[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0]]
    closed: true
segments:
  - {from: [2.5, 0.0], to: [2.5, 1.7], name: south}
  - {from: [2.5, 2.3], to: [2.5, 4.0], name: middle}
  - {from: [2.5, 1.7], to: [3.5, 1.7], name: passage_south}
  - {from: [2.5, 2.3], to: [3.5, 2.3], name: passage_north}
  - {from: [3.5, 0.0], to: [3.5, 1.7], name: south2}
  - {from: [3.5, 2.3], to: [3.5, 4.0], name: middle2}
start: {x: 1.0, y: 2.0, theta_deg: 0}
goals:
  destination: {x: 5.0, y: 2.0, theta_deg: 0}
