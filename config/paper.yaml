# Paper scale: 2,789 assemblies and the paper's hyper-parameters; meant for a GPU
# host or a cluster (see profiles/gpu and profiles/slurm).
name: paper
seed: 0

dataset:
  n_assemblies: 2789
  families: []
  imports: []
  n_points: 1000
  trajectory_steps: 12
  splits: {train: 0.8, val: 0.1, test: 0.1}
  max_overlap: 0.01
  workers: 16
