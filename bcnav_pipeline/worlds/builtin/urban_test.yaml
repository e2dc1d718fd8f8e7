# The paper's Unity semi-urban testing scene (Fig. 3D): 48 x 21 m. A 9 m street between a
# north row and a south row of buildings, with orange crates (avoidance targets, the paper's
# "blue" label) and red/yellow crates (ordinary obstacles), and lamp posts next to facades.
# Frame: origin at the lower-left corner, x east, y north, metres.
name: urban_test
description: >-
  48 x 21 m semi-urban street (paper Fig. 3D): five buildings, three orange crate clusters,
  two red/yellow crate groups and five lamp posts.
size_xy_m: [48.0, 21.0]
target_labels: [crate_orange]
obstacles:
  - {name: wall_south, label: wall, center_xy_m: [24.0, 0.1], size_xy_m: [48.0, 0.2], height_m: 2.5}
  - {name: wall_north, label: wall, center_xy_m: [24.0, 20.9], size_xy_m: [48.0, 0.2], height_m: 2.5}
  - {name: wall_west, label: wall, center_xy_m: [0.1, 10.5], size_xy_m: [0.2, 21.0], height_m: 2.5}
  - {name: wall_east, label: wall, center_xy_m: [47.9, 10.5], size_xy_m: [0.2, 21.0], height_m: 2.5}
  - {name: building_n1, label: building, center_xy_m: [5.1, 17.4], size_xy_m: [9.8, 6.8], height_m: 9.0}
  - {name: building_n2, label: building, center_xy_m: [22.0, 17.9], size_xy_m: [12.0, 5.8], height_m: 12.0}
  - {name: building_n3, label: building, center_xy_m: [40.9, 17.4], size_xy_m: [13.8, 6.8], height_m: 8.0}
  - {name: building_s1, label: building, center_xy_m: [17.0, 2.6], size_xy_m: [10.0, 4.8], height_m: 10.0}
  - {name: building_s2, label: building, center_xy_m: [35.0, 2.35], size_xy_m: [10.0, 4.3], height_m: 7.0}
  - {name: lamp_n1, label: lamp_post, shape: cylinder, center_xy_m: [4.0, 13.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n2, label: lamp_post, shape: cylinder, center_xy_m: [22.0, 14.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n3, label: lamp_post, shape: cylinder, center_xy_m: [38.0, 13.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s1, label: lamp_post, shape: cylinder, center_xy_m: [17.0, 5.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s2, label: lamp_post, shape: cylinder, center_xy_m: [35.0, 4.95], radius_m: 0.15, height_m: 4.0}
  - {name: crate_a1, label: crate_orange, center_xy_m: [7.4, 8.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a2, label: crate_orange, center_xy_m: [8.6, 8.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a3, label: crate_orange, center_xy_m: [7.4, 10.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a4, label: crate_orange, center_xy_m: [8.6, 10.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_r1, label: crate_red, center_xy_m: [18.0, 11.5], size_xy_m: [1.2, 1.2], yaw_rad: 0.4, height_m: 1.2}
  - {name: crate_b1, label: crate_red, center_xy_m: [26.0, 8.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_b2, label: crate_red, center_xy_m: [26.0, 10.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c1, label: crate_orange, center_xy_m: [31.8, 9.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c2, label: crate_orange, center_xy_m: [33.0, 9.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c3, label: crate_orange, center_xy_m: [34.2, 9.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_d1, label: crate_orange, center_xy_m: [42.9, 8.0], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_d2, label: crate_orange, center_xy_m: [44.1, 8.0], size_xy_m: [1.2, 1.2], height_m: 1.2}
tasks:
  eval_1: {kind: eval, start_xy_m: [2.0, 9.5], start_yaw_rad: 0.0, goal_xy_m: [14.0, 9.5]}
  eval_2: {kind: eval, start_xy_m: [29.5, 12.0], start_yaw_rad: -0.5, goal_xy_m: [38.0, 7.0]}
  eval_3: {kind: eval, start_xy_m: [37.0, 11.0], start_yaw_rad: -0.6, goal_xy_m: [46.5, 6.5]}
spawn_regions:
  - {min_xy_m: [1.5, 5.0], max_xy_m: [5.5, 12.0]}
  - {min_xy_m: [10.5, 6.5], max_xy_m: [16.0, 12.5]}
  - {min_xy_m: [20.0, 6.5], max_xy_m: [24.0, 13.0]}
  - {min_xy_m: [28.0, 6.0], max_xy_m: [29.8, 13.0]}
  - {min_xy_m: [36.0, 6.0], max_xy_m: [41.0, 12.0]}
  - {min_xy_m: [42.0, 1.5], max_xy_m: [46.5, 5.5]}
  - {min_xy_m: [11.5, 15.0], max_xy_m: [14.5, 19.5]}
