# The simulator's robot (drlth.sim: a 2.2 m x 1.5 m box, LiDAR at the centre with 360
# beams to 15 m, camera 1.1 m ahead and 1.2 m high pitched 10 deg down). `drlth deploy
# replay` of a `drlth sim record` bag and the safety suite use it.
name: drlth-sim
base_frame: base_link
odom_frame: odom
footprint: [[1.1, 0.75], [1.1, -0.75], [-1.1, -0.75], [-1.1, 0.75]]
limits:
  v_max: 2.0          # [m/s] the policy's bound (paper)
  w_max: 1.0          # [rad/s]
  angular_scale: 1.0  # outdoors; 0.5 indoors as the paper does
extrinsics:
  camera: {x: 1.1, y: 0.0, z: 1.2, roll: 0.0, pitch: 0.1745, yaw: 0.0}
  lidar: {x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0}
topics:
  fpv_mask: {name: /drlth/fpv_mask, type: sensor_msgs/msg/Image}
  bev_map: {name: /drlth/bev_map, type: sensor_msgs/msg/Image}
  scan: {name: /scan, type: sensor_msgs/msg/LaserScan}
  odom: {name: /odom, type: nav_msgs/msg/Odometry}
  goal: {name: /goal_pose, type: geometry_msgs/msg/PoseStamped}
  cmd_vel: {name: /cmd_vel, type: geometry_msgs/msg/TwistStamped}
timeouts: {fpv_s: 0.3, bev_s: 0.3, scan_s: 0.3, odom_s: 0.2, loop_s: 0.25, cmd_s: 0.5}
goal: {subgoal_spacing_m: 10.0, subgoal_max_deviation_m: 0.5, subgoal_reach_m: 2.0, goal_reach_m: 1.5}
policy:
  onnx: null          # give --onnx FILE or --checkpoint DIR on the command line
  period_s: 0.1       # the simulator's control period
  threads: 1
  providers: [cpu]
safety:
  enabled: true
  source_timeout_s: 0.3
  stop_hold_s: 0.5
  min_range_m: 0.05
  zones:
    # the footprint plus 0.5 m ahead and 0.1 m at the sides: anything there stops the robot
    - {name: stop, type: stop, min_points: 2,
       polygon: [[1.6, 0.85], [1.6, -0.85], [-1.2, -0.85], [-1.2, 0.85]]}
    # 4 m ahead: half speed
    - {name: slowdown, type: slowdown, min_points: 2, slowdown_ratio: 0.5,
       polygon: [[5.1, 1.0], [5.1, -1.0], [1.1, -1.0], [1.1, 1.0]]}
    # keep 1.5 s between the footprint and the first contact along the command
    - {name: approach, type: approach, min_points: 2, time_before_collision: 1.5,
       simulation_time_step: 0.05}
