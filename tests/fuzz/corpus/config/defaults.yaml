# undergrowth estimator parameters (read by --config)
window_ahead: 1
recenter_distance: 0.5
learn_model: true
grid_anchor: [0, 0]
model:
  bin_size: 0.01
  min_offset: -0.5
  max_offset: 1
  floor_fraction: 0.001
  prior_strength: 200
builder:
  max_tracked_points: 100000
  cell_size: 0.05
  max_points_per_cell: 16
  corridor_margin: 0.05
  look_ahead: 10
  wheel_clearance: 0.1
  height_band: 3
  drop_behind_margin: 0.1
  retain_margin: 0.5
  forgetting_half_life: 30
  forget_when_stationary: false
  stationary_distance: 0.001
  max_sweep_distance: 5
  seed: 0
grid:
  cols: 100
  rows: 100
  resolution: 0.1
  lambda_g: 3
  sigma_g: 0.03
  weighting: normalised
  tempering_count: 10
  proposal_sigma: 0.1
  bound_below: 0.3
  bound_above: 0.1
  bound_radius: 1
  bridge_radius: 5
  init_subdivisions: 1
  sweeps_per_update: 8
  budget_ms: 0
  sample_period: 1
  average_window: 50
  horizon_frames: 0
  threads: 1
  seed: 1
stereo:
  min_range: 0.5
  max_range: 20
  border: 0
  min_texture: 1.5
  drop_unchecked_left: true
  uniqueness_ratio: 10
  speckle_window_size: 100
  below_ground_filter: true
  below_ground_margin: 0.5
  below_ground_max_grade_deg: 15
