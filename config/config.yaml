# Default scale: the whole paper, small, on 2 CPU cores (under an hour).
# Every key is described in workflow/schemas/config.schema.yaml.
name: default
seed: 0

dataset:
  n_assemblies: 60
  families: []        # empty: every procedural family, equal weights
  imports: []         # real assembly folders: [{path: ..., format: auto}]
  n_points: 1000
  trajectory_steps: 12
  splits: {train: 0.8, val: 0.1, test: 0.1}
  max_overlap: 0.01
  workers: 2

bench:
  dataset_assemblies: 12

metrics:
  split: test
  pa_threshold: 0.01
  match_identical_parts: true
  match_clamp: 1.0
  quartiles: [0.25, 0.5, 0.75]
  step_bin_edges: [2, 3, 4, 5, 6, 8, 10, 13, 17]
  ci_level: 0.95
  bootstrap_resamples: 1000
  text_effect_bins: 10
