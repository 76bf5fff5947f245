window_ahead: -3.5
grid:
  cols: 20
  rows: 0x10
  weighting: tempered
  seed: 18446744073709551615
stereo:
  border: 2
