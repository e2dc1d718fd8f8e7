# The paper's Gazebo testing room (Fig. 3B): 21 x 17 m, two large blue boxes, brick walls
# from the north and south walls, orange Jersey barriers. Frame as in simple_train.yaml.
name: simple_test
description: >-
  21 x 17 m enclosed room (paper Fig. 3B): two large blue boxes, brick walls reaching in from
  the north and south walls, and four orange Jersey barriers.
size_xy_m: [21.0, 17.0]
target_labels: [blue_box]
obstacles:
  - {name: wall_south, label: wall, center_xy_m: [10.5, 0.1], size_xy_m: [21.0, 0.2], height_m: 2.5}
  - {name: wall_north, label: wall, center_xy_m: [10.5, 16.9], size_xy_m: [21.0, 0.2], height_m: 2.5}
  - {name: wall_west, label: wall, center_xy_m: [0.1, 8.5], size_xy_m: [0.2, 17.0], height_m: 2.5}
  - {name: wall_east, label: wall, center_xy_m: [20.9, 8.5], size_xy_m: [0.2, 17.0], height_m: 2.5}
  - {name: blue_box_west, label: blue_box, center_xy_m: [7.0, 8.5], size_xy_m: [2.4, 2.4], height_m: 1.5}
  - {name: blue_box_east, label: blue_box, center_xy_m: [14.0, 8.5], size_xy_m: [2.4, 2.4], height_m: 1.5}
  - {name: brick_wall_north, label: brick_wall, center_xy_m: [10.5, 14.5], size_xy_m: [0.3, 4.6], height_m: 1.2}
  - {name: brick_wall_south, label: brick_wall, center_xy_m: [10.5, 2.5], size_xy_m: [0.3, 4.6], height_m: 1.2}
  - {name: jersey_nw, label: jersey_barrier, center_xy_m: [3.2, 12.5], size_xy_m: [0.6, 2.0], height_m: 0.8}
  - {name: jersey_se, label: jersey_barrier, center_xy_m: [17.8, 4.5], size_xy_m: [0.6, 2.0], height_m: 0.8}
  - {name: jersey_ne, label: jersey_barrier, center_xy_m: [17.0, 13.0], size_xy_m: [2.0, 0.6], yaw_rad: 0.6, height_m: 0.8}
  - {name: jersey_sw, label: jersey_barrier, center_xy_m: [4.0, 4.0], size_xy_m: [2.0, 0.6], yaw_rad: -0.6, height_m: 0.8}
tasks:
  eval_1: {kind: eval, start_xy_m: [2.0, 8.5], start_yaw_rad: 0.0, goal_xy_m: [19.0, 8.5]}
  eval_2: {kind: eval, start_xy_m: [7.0, 2.0], start_yaw_rad: 1.5708, goal_xy_m: [7.0, 15.0]}
  eval_3: {kind: eval, start_xy_m: [14.0, 15.0], start_yaw_rad: -1.5708, goal_xy_m: [14.5, 2.0]}
spawn_regions:
  - {min_xy_m: [1.2, 6.0], max_xy_m: [4.5, 10.5]}
  - {min_xy_m: [16.5, 7.0], max_xy_m: [19.8, 10.5]}
  - {min_xy_m: [9.2, 6.0], max_xy_m: [11.8, 11.0]}
  - {min_xy_m: [6.2, 1.2], max_xy_m: [9.0, 6.0]}
  - {min_xy_m: [12.0, 12.0], max_xy_m: [15.0, 15.5]}
  - {min_xy_m: [12.0, 1.2], max_xy_m: [16.0, 4.5]}
