format: undergrowth-dataset/1
vehicle:
  wheels:
    - [1.9, 0.62]
    - [1.9, -0.62]
    - [0.0, 0.62]
    - [0.0, -0.62]
  wheel_width: 0.25
  contact_length: 0.15
sensor:
  type: points
  T_base_sensor: [1, 0, 0, 1.9,  0, 1, 0, 0.375,  0, 0, 1, 1.55,  0, 0, 0, 1]
