# An AgileX Scout-class UGV (skid steer, about 0.93 m x 0.70 m) with a Velodyne VLP-16 on
# top and a forward camera, as in the paper's real-robot test (an AGX Orin on board).
# Measure the extrinsics of your own robot; the numbers below are an example.
name: scout
base_frame: base_link
odom_frame: odom
footprint: [[0.47, 0.36], [0.47, -0.36], [-0.47, -0.36], [-0.47, 0.36]]
limits:
  v_max: 1.5          # [m/s] below the Scout's top speed, and inside the policy's [0, 2]
  w_max: 1.0          # [rad/s]
  angular_scale: 0.5  # the paper halves the angular velocity indoors; 1.0 outdoors
extrinsics:
  camera: {x: 0.35, y: 0.0, z: 0.60, roll: 0.0, pitch: 0.1745, yaw: 0.0}
  lidar: {x: 0.10, y: 0.0, z: 0.75, roll: 0.0, pitch: 0.0, yaw: 0.0}
topics:
  camera: {name: /camera/color/image_raw, type: sensor_msgs/msg/Image}
  fpv_mask: {name: /drlth/fpv_mask, type: sensor_msgs/msg/Image}
  bev_map: {name: /drlth/bev_map, type: sensor_msgs/msg/Image}
  scan: {name: /velodyne_points, type: sensor_msgs/msg/PointCloud2}
  odom: {name: /odom, type: nav_msgs/msg/Odometry}
  goal: {name: /goal_pose, type: geometry_msgs/msg/PoseStamped}
  route: {name: /drlth/route, type: nav_msgs/msg/Path}
  cmd_vel: {name: /cmd_vel, type: geometry_msgs/msg/Twist}
  status: {name: /drlth/status, type: std_msgs/msg/String}
timeouts: {fpv_s: 0.3, bev_s: 0.3, scan_s: 0.3, odom_s: 0.2, loop_s: 0.25, cmd_s: 0.5}
goal: {subgoal_spacing_m: 10.0, subgoal_max_deviation_m: 0.5, subgoal_reach_m: 2.0, goal_reach_m: 1.5}
policy:
  onnx: drlth-town02.onnx   # next to this file; `drlth export --checkpoint ... --out ...`
  period_s: 0.1
  threads: 1
  providers: [tensorrt, cuda, cpu]
  engine_cache: /var/cache/drlth/trt
safety:
  enabled: true
  source_timeout_s: 0.3
  stop_hold_s: 1.0
  min_range_m: 0.3          # the VLP-16 sees the robot's own top plate below this
  min_height_m: 0.1         # cloud points below this (base frame) are ground
  max_height_m: 1.5         # and above this, overhangs the robot passes under
  zones:
    - {name: stop, type: stop, min_points: 4,
       polygon: [[0.8, 0.45], [0.8, -0.45], [-0.55, -0.45], [-0.55, 0.45]]}
    - {name: slowdown, type: slowdown, min_points: 4, slowdown_ratio: 0.4,
       polygon: [[2.0, 0.6], [2.0, -0.6], [0.47, -0.6], [0.47, 0.6]]}
    - {name: limit, type: limit, min_points: 4, linear_limit: 0.5, angular_limit: 0.5,
       polygon: [[1.5, 1.5], [1.5, -1.5], [-1.5, -1.5], [-1.5, 1.5]]}
    - {name: approach, type: approach, min_points: 4, time_before_collision: 2.0,
       simulation_time_step: 0.1}
