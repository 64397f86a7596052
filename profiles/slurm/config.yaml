# A Slurm cluster through snakemake-executor-plugin-slurm.
# Training jobs carry gres = gpu:<GPUs> from their rule (train.distributed.nproc
# when train.distributed.enabled, else 1), which the executor passes as --gres.
executor: slurm
jobs: 64
latency-wait: 60
rerun-incomplete: true
printshellcmds: true
default-resources:
  slurm_partition: cpu
  runtime: 120
  mem_mb: 8000
  cpus_per_task: 2
set-resources:
  train_order:
    slurm_partition: gpu
    runtime: 720
    mem_mb: 32000
    cpus_per_task: 8
  train_variant:
    slurm_partition: gpu
    runtime: 720
    mem_mb: 32000
    cpus_per_task: 8
  simulate_rollouts:
    slurm_partition: gpu
    slurm_extra: "'--gres=gpu:1'"
    runtime: 240
    mem_mb: 16000
  simulate_ground_truth:
    slurm_partition: gpu
    slurm_extra: "'--gres=gpu:1'"
    runtime: 240
    mem_mb: 16000
  dataset_build:
    cpus_per_task: 32
    mem_mb: 64000
    runtime: 240
