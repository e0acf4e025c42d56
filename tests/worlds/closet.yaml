# A closet without a door in the north-east corner of a 5 m × 4 m room: its two walls inside the room
# face the robot from the start, and the goal is inside it, 0.3 m from its west wall. Its inside is
# never seen and never reachable: a plan to the goal fails with unreachable for as long as the mission
# waits. The nearest point the robot may reach is in front of the closet's west wall, 2 m from the
# start.
version: 1
name: closet
description: "a goal inside a closet without a door, across the room from the start"
walls:
  - name: room
    points: [[0.0, 0.0], [5.0, 0.0], [5.0, 4.0], [0.0, 4.0]]
    closed: true
segments:
  - {from: [3.5, 4.0], to: [3.5, 2.5], name: closet_west}
  - {from: [3.5, 2.5], to: [5.0, 2.5], name: closet_south}
start: {x: 2.0, y: 1.8, theta_deg: 45}
goals:
  destination: {x: 3.8, y: 3.4, theta_deg: 0}
