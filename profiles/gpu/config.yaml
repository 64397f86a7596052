# One multi-GPU host: training and simulation jobs ask for GPUs as resources;
# Snakemake runs as many at once as the host has (set gpus to the card count).
# train_order/train_variant ask for train.distributed.nproc GPUs when
# train.distributed.enabled (one torchrun job over them), else for one; gpus
# must then be at least that nproc, or those jobs never start.
cores: 16
resources:
  - gpus=1
printshellcmds: true
rerun-incomplete: true
default-resources:
  - gpus=0
set-resources:
  # the Newton jobs: one at a time on the card (a 2,048-world batch holds several GiB)
  - simulate_rollouts:gpus=1
  - simulate_ground_truth:gpus=1
  - simulate_gt_arm:gpus=1
  - physics_postprocess:gpus=1
