# A closet without a door in the north-east corner of a 5 m × 4 m room: its two walls inside the room
# face the robot from the start, and the goal is inside it, 0.6 m from its west wall. Its inside is
# never seen and never reachable: a plan to the goal fails with unreachable for as long as the mission
# waits. The nearest point the robot may reach is in front of the closet's west wall, 2 m from the
# start.
#
# Not nearer the wall: standing in front of it, the robot sees the wall under D_min, and a cell seen so
# close keeps its whole square for the planner (MapPipeline.surfaces). At 45° to the grid a square
# reaches 0.2 m past the wall's face, and a cell that had been a wall for seconds then blocks a goal
# 0.3 m inside, which ends the mission as goal_blocked, not unreachable, depending on when the robot
# gets there.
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
  destination: {x: 4.1, y: 3.4, theta_deg: 0}
