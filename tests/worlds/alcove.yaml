# The robot starts at the back of an alcove 0.40 m wide (its body is 0.381 m) and 1 m deep, opening to
# the east. The close-range layer maps the alcove's sides within a few scans of the daemon's start;
# every cell the robot could stand in then touches them (the lethal region) and no free cell is within
# planner.start_escape_m: a plan from here fails with start_blocked until the robot is out.
version: 1
name: alcove
description: "the start at the back of an alcove barely wider than the robot"
walls:
  - name: room
    points: [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
    closed: true
segments:
  - {from: [0.0, 1.8], to: [1.0, 1.8], name: alcove_south}
  - {from: [0.0, 2.2], to: [1.0, 2.2], name: alcove_north}
start: {x: 0.45, y: 2.0, theta_deg: 0}
goals:
  destination: {x: 3.0, y: 2.0, theta_deg: 0}
