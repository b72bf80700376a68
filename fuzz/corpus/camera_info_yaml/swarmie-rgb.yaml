image_width: 320
image_height: 240
camera_name: swarmie-rgb
camera_matrix:
  rows: 3
  cols: 3
  data:
  - 376.711141
  - 0.0
  - 159.282944
  - 0.0
  - 376.065748
  - 119.710353
  - 0.0
  - 0.0
  - 1.0
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data:
  - 0.128368
  - -0.726078
  - 0.006426
  - -0.002841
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
  - 375.376709
  - 0.0
  - 158.129592
  - 0.0
  - 0.0
  - 376.681763
  - 119.967005
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
swarmcam_mount:
  forward_m: 0.12
  left_m: -0.03
  height_m: 0.195
  pitch_deg: 25.878621815661326
swarmcam_sensor:
  model: webcam_rgb
