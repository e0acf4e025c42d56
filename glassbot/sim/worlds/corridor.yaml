# corridor — our own world, not from the paper: an office corridor walled with glass on one side.
#
# Where it comes from: invented to test generalisation beyond the paper's small room: a long,
# straight glass wall (ten panes) with the robot driving along it, offices behind it, and a plain
# opaque wall opposite, whose mirror image in the glass falls inside the offices. Dimensions are
# typical of office buildings, not measured anywhere: corridor 12 m × 2 m; 10 mm toughened glass
# partitions (thicker than the paper's 5 mm), 1.155 m panes with 5 cm × 4 cm frame posts; offices
# 3 m deep, 2.4 m wide, partition walls meeting the glass at every second post, a cupboard against
# one office's back wall. Unlike the paper's rooms, the office partitions touch the glass (behind
# a post), as in real buildings: the paper's assumption 2 holds along the panes, not at those posts.
version: 1
name: corridor
description: "12 m office corridor: opaque wall on the south, ten glass panes to the offices on the north"
walls:
  - name: outline
    points: [[0.0, 0.0], [12.0, 0.0], [12.0, 5.0], [0.0, 5.0]]
    closed: true
  - {name: partition1, points: [[2.385, 2.02], [2.385, 5.0]]}
  - {name: partition2, points: [[4.795, 2.02], [4.795, 5.0]]}
  - {name: partition3, points: [[7.205, 2.02], [7.205, 5.0]]}
  - {name: partition4, points: [[9.615, 2.02], [9.615, 5.0]]}
glass_walls:
  - name: offices
    from: [0.0, 2.0]
    to: [12.0, 2.0]
    panes: 10
    thickness: 0.010
    post: [0.05, 0.04]
posts:
  - {name: cupboard, center: [3.6, 4.75], size: [1.0, 0.5], remission: 0.5}
start: {x: 0.80, y: 0.90, theta_deg: 0}
goals:
  far_end: {x: 11.20, y: 0.90, theta_deg: 0}
  middle: {x: 6.00, y: 1.00, theta_deg: 180}
drives:
  # Like the paper's method 1, along the whole glass wall at 30 cm.
  method1:
    kind: along
    wall: [[0.40, 2.0], [11.60, 2.0]]
    side: right
    distance: 0.30
    speed: 0.3
  # Like method 2: from the opaque side towards the glass at 45°, then along it at 30 cm.
  method2:
    kind: approach
    start: [0.60, 0.45]
    angle_deg: 45
    wall: [[0.40, 2.0], [11.60, 2.0]]
    side: right
    distance: 0.30
    speed: 0.3
  # Down the middle of the corridor, 1 m from the glass.
  middle:
    kind: along
    wall: [[0.60, 2.0], [11.40, 2.0]]
    side: right
    distance: 1.00
    speed: 0.3
