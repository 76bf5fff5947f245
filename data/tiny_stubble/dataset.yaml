format: undergrowth-dataset/1
vehicle:
  wheels:  # contact points in the base frame [m]
    - [1.9, 0.62]
    - [1.9, -0.62]
    - [0.0, 0.62]
    - [0.0, -0.62]
  wheel_width: 0.25
  contact_length: 0.15
sensor:
  type: points
  T_base_sensor: [0.0, -0.25881904510252074, 0.9659258262890683, 1.9,  -1.0, 0.0, 0.0, 0.375,  0.0, -0.9659258262890683, -0.25881904510252074, 1.55,  0.0, 0.0, 0.0, 1.0]
ground_truth:
  file: ground_truth.tif
  origin: [0.0, 0.0]  # world x, y of the outer corner of cell (row 0, col 0) [m]
  resolution: 0.1  # [m]
