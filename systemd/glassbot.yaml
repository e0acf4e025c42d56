# /etc/glassbot/glassbot.yaml — example configuration. Every key is optional; `glassbot config check`
# prints the effective config and names any typo with its path. Units: metres, radians, seconds.
version: 1
lidar:
  host: 192.168.0.1        # the LMS100's factory address
  port: 2111               # CoLa-A (2112 answers in CoLa-B; glassbot speaks CoLa-A)
  scan_frequency_hz: 25
  angular_resolution_deg: 0.25
  mount: {x: 0.021, y: 0.0, theta: 0.0}   # measure yours: laser centre relative to the wheel axle centre
base:
  port: /dev/ttyUSB0       # or /dev/p3dx with the udev rule
  baud: 9600
  subclass: p3dx-sh        # "p3dx" for the old H8 controller (DistConvFactor 0.485)
mapper:                    # Table 1 of Jung et al. 2020
  resolution_m: 0.15
  th_non_glass: 5
  th_glass: 1
  th_glass_surface: 3
  neighbor_r: 1
  d_min_m: 0.5
  d_max_m: 20.0
robot:                     # the footprint around the centre of rotation (P3-DX datasheet); measure yours
  length_m: 0.455
  width_m: 0.381
  front_m: 0.210           # centre of rotation to the front bumper
planner:
  mode: cost               # "paper": Algorithm 3's wavefront over the circumscribed radius + margin_m
  margin_m: 0.12           # beyond the circumscribed radius: paper mode inflation, cost mode doorways
  lethal_margin_m: 0.0     # beyond inscribed radius + half a cell diagonal; > 0.003 closes 0.80 m doors
  cost_scaling_factor: 10.0
  inflation_radius_m: 0.55
  candidates_blocked: false   # true: unconfirmed glass candidates block too (more cautious, more refusals)
follower:
  max_v_m_s: 0.3
  max_omega_rad_s: 0.8
safety:
  stopping_distance_m: 0.35
  near_range_hits: 3  # echoes under 0.5 m that make a cell an obstacle for the planner (0: off)
localization:              # odometry corrected by matching each scan against the map (docs/operations.md)
  enabled: true
  relocalize_m: 1.0        # after a reconnect the robot may have rolled on: search this far, and
  relocalize_deg: 30.0     # this much turned, before mapping again
daemon:
  mission_timeout_s: 600
  plan_retry_s: 15         # no plan (boxed in, no way through yet): hold the robot and retry this long
  # map: /srv/maps/floor2                 # start on a map saved by `glassbot map save` (its frame, its pose)
  # initial_pose: {x: 1.0, y: 2.5, theta_deg: 90}   # where the robot stands in it (else the saved pose)
  # goals_file: /etc/glassbot/goals.yaml  # {name: {x, y, theta_deg}}: glassbot goto --goal NAME
# viz:                     # the Foxglove live view and MCAP recordings (docs/operations.md); needs glassbot[viz]
#   foxglove: {enabled: true, host: 127.0.0.1, port: 8765}   # localhost: an operator comes through ssh -L
#   record: {path: /var/lib/glassbot/recordings, max_file_mb: 512}
