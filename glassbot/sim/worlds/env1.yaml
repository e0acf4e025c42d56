# env1 — Jung et al. 2020, section 6.1 and Figure 11a: three glass panes (objects 1–3) in a line.
#
# From the paper: the room is 4 m × 3.53 m and walled by opaque obstacles on all four sides; the
# panes are "thick sheets of glass with 0.5 cm thickness"; an opaque 5 cm × 4 cm rectangle stands in
# each gap between two panes, as a window frame would.
# Guessed (the text gives no coordinates and Figure 11 is not in our copy): the 4 m side runs along
# x; the glass line runs along x at y = 1.50 m, 2.35 m long, so each pane is 0.75 m; each post is
# 5 cm along the line (it fills the gap) and 4 cm across; the line starts 0.45 m from the west wall
# (too narrow for the robot) and ends 1.20 m from the east wall: that is the way around the glass
# (the P3-DX is 0.381 m wide, and the paper mode's inflated disk needs 2 × 0.43 m). Remissions are the defaults (painted walls
# 0.7, frames 0.4). Nothing opaque stands right behind the glass (the paper's assumption 2): the
# nearest opaque surface behind the panes is the north wall, 2.03 m away.
# The mission of Figure 17 (start and destination with the glass between them, the destination in
# the far part of the room) is `start` → `destination`, the paper's mission; its coordinates are
# guessed like the rest, the destination 1.1 m behind the glass. The two mapping drives of section
# 6.2.1 are `method1` and `method2`.
version: 1
name: env1
description: "Jung et al. 2020, Figure 11a: three 5 mm panes in line, 5 x 4 cm posts in the gaps"
walls:
  - name: room
    points: [[0.0, 0.0], [4.0, 0.0], [4.0, 3.53], [0.0, 3.53]]
    closed: true
glass_walls:
  - name: object
    from: [0.45, 1.50]
    to: [2.80, 1.50]
    panes: 3
    thickness: 0.005
    post: [0.05, 0.04]
start: {x: 1.00, y: 0.60, theta_deg: 0}
goals:
  destination: {x: 1.20, y: 2.60, theta_deg: 90}
drives:
  # Method 1: alongside the glass at 30 cm (robot centre to the panes' centre line), south side.
  method1:
    kind: along
    wall: [[0.45, 1.50], [2.80, 1.50]]
    side: right
    distance: 0.30
    extend: [0.0, 0.30]
    speed: 0.2
  # Method 2: from far away towards the glass at 45°, then parallel to it at 30 cm.
  method2:
    kind: approach
    start: [0.55, 0.45]
    angle_deg: 45
    wall: [[0.45, 1.50], [2.80, 1.50]]
    side: right
    distance: 0.30
    extend: [0.0, 0.30]
    speed: 0.2
    omega: 0.5
