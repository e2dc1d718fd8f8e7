# The paper's Unity semi-urban training scene (Fig. 3C): 62 x 31 m. Buildings line the north
# and south edges; a 13 m boulevard runs east-west between them with crate clusters: orange
# crates (the paper's "blue" semantic label, avoided by the human) and red/yellow crates (the
# paper's "red" label, ordinary obstacles). Lamp posts stand on the pavement next to the
# facades. Frame: origin at the lower-left corner, x east, y north, metres.
name: urban_train
description: >-
  62 x 31 m semi-urban block (paper Fig. 3C): eight buildings, a boulevard with five crate
  clusters (three orange = avoidance targets, two red/yellow), eleven lamp posts.
size_xy_m: [62.0, 31.0]
target_labels: [crate_orange]
obstacles:
  - {name: wall_south, label: wall, center_xy_m: [31.0, 0.1], size_xy_m: [62.0, 0.2], height_m: 2.5}
  - {name: wall_north, label: wall, center_xy_m: [31.0, 30.9], size_xy_m: [62.0, 0.2], height_m: 2.5}
  - {name: wall_west, label: wall, center_xy_m: [0.1, 15.5], size_xy_m: [0.2, 31.0], height_m: 2.5}
  - {name: wall_east, label: wall, center_xy_m: [61.9, 15.5], size_xy_m: [0.2, 31.0], height_m: 2.5}
  # Buildings, north row (faces at y = 22 or 24) and south row (faces at y = 7 .. 9).
  - {name: building_n1, label: building, center_xy_m: [6.1, 26.4], size_xy_m: [11.8, 8.8], height_m: 9.0}
  - {name: building_n2, label: building, center_xy_m: [23.5, 26.4], size_xy_m: [13.0, 8.8], height_m: 12.0}
  - {name: building_n3, label: building, center_xy_m: [41.0, 27.4], size_xy_m: [10.0, 6.8], height_m: 8.0}
  - {name: building_n4, label: building, center_xy_m: [56.4, 26.4], size_xy_m: [10.8, 8.8], height_m: 10.0}
  - {name: building_s1, label: building, center_xy_m: [4.6, 4.1], size_xy_m: [8.8, 7.8], height_m: 8.0}
  - {name: building_s2, label: building, center_xy_m: [20.0, 4.6], size_xy_m: [12.0, 8.8], height_m: 11.0}
  - {name: building_s3, label: building, center_xy_m: [35.5, 3.6], size_xy_m: [9.0, 6.8], height_m: 7.0}
  - {name: building_s4, label: building, center_xy_m: [53.9, 4.1], size_xy_m: [15.8, 7.8], height_m: 9.0}
  # Lamp posts on the pavement, 0.3 m from a facade.
  - {name: lamp_s1, label: lamp_post, shape: cylinder, center_xy_m: [4.5, 8.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s2a, label: lamp_post, shape: cylinder, center_xy_m: [17.0, 9.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s2b, label: lamp_post, shape: cylinder, center_xy_m: [23.0, 9.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s3, label: lamp_post, shape: cylinder, center_xy_m: [35.5, 7.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s4a, label: lamp_post, shape: cylinder, center_xy_m: [50.0, 8.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_s4b, label: lamp_post, shape: cylinder, center_xy_m: [57.0, 8.45], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n1, label: lamp_post, shape: cylinder, center_xy_m: [6.0, 21.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n2a, label: lamp_post, shape: cylinder, center_xy_m: [20.0, 21.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n2b, label: lamp_post, shape: cylinder, center_xy_m: [27.0, 21.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n3, label: lamp_post, shape: cylinder, center_xy_m: [41.0, 23.55], radius_m: 0.15, height_m: 4.0}
  - {name: lamp_n4, label: lamp_post, shape: cylinder, center_xy_m: [56.0, 21.55], radius_m: 0.15, height_m: 4.0}
  # Crate clusters on the boulevard (1.2 m crates, touching).
  - {name: crate_e1, label: crate_orange, center_xy_m: [10.0, 14.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_e2, label: crate_orange, center_xy_m: [10.0, 16.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a1, label: crate_orange, center_xy_m: [19.4, 14.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a2, label: crate_orange, center_xy_m: [20.6, 14.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a3, label: crate_orange, center_xy_m: [19.4, 16.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_a4, label: crate_orange, center_xy_m: [20.6, 16.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_b1, label: crate_red, center_xy_m: [30.0, 14.9], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_b2, label: crate_red, center_xy_m: [30.0, 16.1], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c1, label: crate_orange, center_xy_m: [38.8, 15.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c2, label: crate_orange, center_xy_m: [40.0, 15.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_c3, label: crate_orange, center_xy_m: [41.2, 15.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_d1, label: crate_red, center_xy_m: [49.4, 15.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
  - {name: crate_d2, label: crate_red, center_xy_m: [50.6, 15.5], size_xy_m: [1.2, 1.2], height_m: 1.2}
tasks:
  # human_1 and human_2 pass an orange (target) crate cluster and then a red one of the same
  # size, both at the ordinary route's clearance, so the label explains the berth.
  human_1: {kind: human, start_xy_m: [13.5, 15.5], start_yaw_rad: 0.0, goal_xy_m: [35.0, 15.5]}
  human_2: {kind: human, start_xy_m: [33.5, 13.0], start_yaw_rad: 0.0, goal_xy_m: [55.0, 15.5]}
  human_3: {kind: human, start_xy_m: [20.0, 11.0], start_yaw_rad: 1.5708, goal_xy_m: [20.0, 19.8]}
  eval_1: {kind: eval, start_xy_m: [5.0, 16.5], start_yaw_rad: 0.0, goal_xy_m: [15.5, 14.0]}
  eval_2: {kind: eval, start_xy_m: [36.0, 20.0], start_yaw_rad: -0.8, goal_xy_m: [44.5, 11.0]}
  eval_3: {kind: eval, start_xy_m: [46.0, 14.0], start_yaw_rad: 3.1416, goal_xy_m: [34.0, 17.5]}
spawn_regions:
  - {min_xy_m: [2.0, 10.5], max_xy_m: [8.0, 20.0]}
  - {min_xy_m: [12.0, 11.0], max_xy_m: [17.5, 20.0]}
  - {min_xy_m: [22.5, 11.0], max_xy_m: [28.0, 20.0]}
  - {min_xy_m: [32.0, 9.5], max_xy_m: [37.0, 21.0]}
  - {min_xy_m: [43.0, 10.5], max_xy_m: [47.5, 21.0]}
  - {min_xy_m: [53.0, 10.5], max_xy_m: [60.0, 20.0]}
  - {min_xy_m: [41.3, 1.5], max_xy_m: [44.7, 7.0]}
