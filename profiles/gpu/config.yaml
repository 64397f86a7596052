# One multi-GPU host: training and simulation jobs ask for GPUs as resources;
# Snakemake runs as many at once as the host has (set gpus to the card count).
cores: 16
resources:
  - gpus=1
printshellcmds: true
rerun-incomplete: true
default-resources:
  - gpus=0
set-resources:
  - train_variant:gpus=1
  - simulate_rollouts:gpus=1
  - simulate_ground_truth:gpus=1
