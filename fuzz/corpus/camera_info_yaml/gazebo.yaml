image_width: 320
image_height: 240
camera_name: gazebo
camera_matrix:
  rows: 3
  cols: 3
  data:
  - 288.64456604576435
  - 0.0
  - 159.5
  - 0.0
  - 288.64456604576435
  - 119.5
  - 0.0
  - 0.0
  - 1.0
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
rectification_matrix:
  rows: 3
  cols: 3
  data:
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
projection_matrix:
  rows: 3
  cols: 4
  data:
  - 288.64456604576435
  - 0.0
  - 159.5
  - 0.0
  - 0.0
  - 288.64456604576435
  - 119.5
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
swarmcam_mount:
  forward_m: 0.145
  left_m: -0.0162
  height_m: 0.195
  pitch_deg: 35.9817495342157
swarmcam_sensor:
  model: gazebo
