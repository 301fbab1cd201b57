# expect: 4:53 skill 'align_with_aruco' parameter 'look_q_rad': expected a list of 5 values, got 3
mission: m
scene: office
tree: {align_with_aruco: {marker_id: 7, look_q_rad: [0.0, 1.0, 2.0]}}
