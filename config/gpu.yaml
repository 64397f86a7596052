# One GPU host (16 cores, one NVIDIA H100 or H200, the workflow's wheels installed offline with
# scripts/install_gpu_wheels.sh): the paper's scale, run as
#   snakemake --cores 16 --profile profiles/gpu --configfile config/gpu.yaml
# This is config/paper.yaml with the keys marked "GPU:" changed; every other key is the paper's.
# Rendering goes through EGL on the NVIDIA driver, encoders and training run on CUDA
# (device: auto), Newton runs batched on CUDA. The scale: the scaling curve (README) still
# gains between 240 and 480 training assemblies, so the GPU host builds all of the paper's
# 2,789 (2,231 for training); D = 768 is the paper's width (Manual-PA's).
name: gpu                 # GPU: results/gpu, beside results/paper
seed: 0
variants: config/variants.tsv

dataset:
  n_assemblies: 2789
  families: []
  family_weights: {bayonet: 1.5, twist_tube: 1.5, threaded: 1.5}
  imports: []
  n_points: 1000
  splits: {train: 0.8, val: 0.1, test: 0.1}
  max_overlap: 0.01
  workers: 16

bench:
  dataset_assemblies: 50
  render_diagrams: 64       # diagrams timed per output size
  render_sizes: [224, 512]
  rollouts_single: 4       # rollouts timed one after another, per scene
  rollouts_batch: 64       # worlds timed in one Newton model, per scene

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
  train_split_assemblies: 60   # the fit table scores a seeded 60 of the training split (0: all of it), as config.yaml

manuals:
  workers: 8            # GPU: one EGL context per process on the NVIDIA driver (not yet run there)
  sizes: [224, 512]
  table_size: 224
  score_size: 224
  azimuths_deg: [45.0, 135.0, 225.0, 315.0]
  elevations_deg: [35.264, -35.264]
  up_axis: z
  margin: 0.06
  crease_deg: 35.0
  depth_tol: 0.004
  supersample: 2
  line_width: 1.0
  visibility_lambda: 0.05
  keep_all_cameras: false
  group_tol: 0.05
  contact_frac: 0.02
  twist_min_deg: 15.0
  writer: template    # "openai": an OpenAI-compatible server, see manuals.llm
  llm:
    base_url: null    # null: $OPENAI_BASE_URL
    model: gpt-4.1
    api_key_env: OPENAI_API_KEY
    base_url_env: OPENAI_BASE_URL
    timeout_s: 60.0
    max_retries: 2
    temperature: 0.0

sim:
  device: cuda         # GPU: fail rather than fall back to the CPU (hours at this scale)
  solver: xpbd
  dt: 0.1
  substeps: 60
  gravity: 0.0
  ka: 0.0
  kd: 1000.0
  ke: 100000.0
  kf: 0.0
  mu: 0.0
  restitution: 0.0
  thickness: -0.005    # Newton's margin; the paper's 1e-5 blocks 10 % of true steps that slide face to face (README)
  gap: 0.02
  friction_override: false
  unit_length: 10.0
  max_triangles: 2500
  max_decimation_error: 0.01
  max_substep_motion: 0.02
  collide_every: 1
  batch_size: 2048     # worlds in flight; cut into models under Newton's triangle-pair limit (sim/rollout.py)
  split: test
  max_assemblies: 0    # every test assembly simulated, as paper.yaml
  chunk_assemblies: 64
  workers: 1           # one process drives the GPU

sim_experiments:      # friction ablation and physics post-processing (appendix)
  friction_thickness: 1.0e-5   # the friction replays use the paper's margin: under a negative one friction has nothing to act on
  offset_fraction: 0.005   # sideways start offset of the perturbed replay, share of the assembly size
  postprocess_variant: assemblydyno
  postprocess_setting: gt_order

report:
  qualitative_variant: assemblydyno
  qualitative_setting: gt_order
  qualitative_assemblies: 3
  qualitative_max_steps: 6
  manual_links: 5
  split: test

features:
  image_encoder:
    kind: mobilenet_v2  # the paper uses DINOv3: kind: dino, path: <local checkpoint folder>
    path: null
    size: 224
    batch_size: 64
  text_encoder:
    kind: minilm        # the paper uses Qwen3-Embedding: kind: qwen3, path: <local checkpoint folder>
    path: null
    batch_size: 128
  mask_steps: 2
  pca_channels: 0       # the tokens as the encoder gives them, as in the paper (config.yaml: their 128 principal components)

model:
  dim: 768              # Manual-PA's width
  heads: 8
  order_layers: 2
  part_layers: 6
  time_layers: 2
  dropout: 0.0
  pointnet_channels: [64, 64, 64, 128, 1024]
  max_parts: 20

train:
  bn_assemblies: 0      # precise batch norm over the whole training split (config.yaml: a fixed 160)
  # speed settings, paper.yaml's and the schema's defaults written out (measured on an H200, paper-scale model, batch 64,
  # docs/gpu_run.md): fp32 5.91 steps/s; bf16 autocast + fused AdamW 3.08 (host-bound); compile failed
  precision: fp32       # bf16 measured slower here
  fused_optimizer: false  # measured only together with bf16
  compile: false        # torch.compile raised on this model
  epochs: 1000
  order_epochs: 1000
  batch_size: 64
  lr: 4.0e-5
  weight_decay: 1.0e-4
  betas: [0.9, 0.999]
  lr_step_epochs: 0
  lr_gamma: 0.9
  grad_clip: 20.0
  tau: 0.07
  manualpa_tau: 0.75
  sinkhorn_rounds: 3
  n_points: 1000
  loss_points: 256
  device: auto
  distributed:          # enabled: true trains each model on nproc GPUs (torchrun); batch_size stays 64
    enabled: false
    nproc: 4
    backend: auto
    accumulation: 1

planner:                # assembly-by-disassembly planner; lengths relative to the assembly size L
  contact_margin_rel: 1.0e-3
  sample_spacing_rel: 0.01
  min_samples: 300
  max_samples: 2000
  step_rel: 0.01
  step_thickness_frac: 0.5
  min_step_rel: 0.002
  max_travel_rel: 2.0
  max_rotation_deg: 90.0
  screw_pitches_rel: []
  screw_pitch_diameter_ratio: 0.0
  axis_merge_deg: 5.0
  revisit_rel: 0.01
  exit_margin_part_rel: 0.1
  exit_margin_rel: 0.02
  max_depth: 4
  max_expansions_per_path: 800
  max_expansions: 12000
  path_time_limit_s: 120.0      # ATA: 120 s per path
  assembly_time_limit_s: 1800.0

trajectory:
  n_poses: 12
  categories:
    stationary_rel: 1.0e-4
    rotation_deg: 30.0
    insertion_part_rel: 0.5

classical:            # RRT / RRT-Connect from predicted final poses (appendix); worst case steps x 120 s x 2 planners
  planners: [RRT, RRT-Connect]
  time_limits_s: [1, 2, 5, 10, 30, 60, 120]
  setting: gt_order
  split: test
  max_steps: null     # every step >= 1 of the test split
  bounds_margin_rel: 1.0
  resolution_rel: 0.01
  run_on_invalid_goal: false
  move_start_out: true
