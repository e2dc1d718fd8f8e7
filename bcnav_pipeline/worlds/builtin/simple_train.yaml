# The paper's Gazebo training room (Fig. 3A): 10 x 12 m, brick walls, one large blue box
# between start and goal, orange Jersey barriers. World frame: origin at the lower-left
# corner, x east, y north, metres; yaw in radians, CCW positive.
name: simple_train
description: >-
  10 x 12 m enclosed room (paper Fig. 3A): a large blue box in the middle, brick wall stubs
  and orange Jersey barriers along the walls.
size_xy_m: [10.0, 12.0]
target_labels: [blue_box]
obstacles:
  - {name: wall_south, label: wall, center_xy_m: [5.0, 0.1], size_xy_m: [10.0, 0.2], height_m: 2.5}
  - {name: wall_north, label: wall, center_xy_m: [5.0, 11.9], size_xy_m: [10.0, 0.2], height_m: 2.5}
  - {name: wall_west, label: wall, center_xy_m: [0.1, 6.0], size_xy_m: [0.2, 12.0], height_m: 2.5}
  - {name: wall_east, label: wall, center_xy_m: [9.9, 6.0], size_xy_m: [0.2, 12.0], height_m: 2.5}
  - {name: blue_box, label: blue_box, center_xy_m: [5.0, 6.0], size_xy_m: [2.4, 2.0], height_m: 1.5}
  - {name: brick_wall_south, label: brick_wall, center_xy_m: [3.0, 1.2], size_xy_m: [0.3, 2.0], height_m: 1.2}
  - {name: brick_wall_north, label: brick_wall, center_xy_m: [7.0, 10.8], size_xy_m: [0.3, 2.0], height_m: 1.2}
  - {name: jersey_west, label: jersey_barrier, center_xy_m: [0.9, 8.8], size_xy_m: [1.4, 0.6], height_m: 0.8}
  - {name: jersey_east, label: jersey_barrier, center_xy_m: [9.0, 3.0], size_xy_m: [1.6, 0.6], height_m: 0.8}
tasks:
  # Each human task passes an ordinary obstacle (a brick-wall stub or a Jersey barrier end) and
  # the blue box, both at the ordinary route's clearance, so the label explains the berth.
  human_1: {kind: human, start_xy_m: [1.5, 1.3], start_yaw_rad: 1.5708, goal_xy_m: [8.5, 8.0]}
  human_2: {kind: human, start_xy_m: [8.7, 1.5], start_yaw_rad: 2.36, goal_xy_m: [3.0, 10.5]}
  human_3: {kind: human, start_xy_m: [1.5, 5.0], start_yaw_rad: 0.0, goal_xy_m: [8.6, 10.6]}
  eval_1: {kind: eval, start_xy_m: [8.5, 6.0], start_yaw_rad: 3.1416, goal_xy_m: [1.5, 6.5]}
  eval_2: {kind: eval, start_xy_m: [3.5, 10.5], start_yaw_rad: -1.5708, goal_xy_m: [6.5, 1.5]}
  eval_3: {kind: eval, start_xy_m: [8.5, 10.0], start_yaw_rad: -2.3, goal_xy_m: [1.5, 2.5]}
spawn_regions:
  - {min_xy_m: [4.2, 1.2], max_xy_m: [7.0, 2.0]}
  - {min_xy_m: [3.0, 10.2], max_xy_m: [5.8, 10.8]}
  - {min_xy_m: [1.2, 4.0], max_xy_m: [2.6, 7.5]}
  - {min_xy_m: [7.4, 4.5], max_xy_m: [8.8, 8.5]}
