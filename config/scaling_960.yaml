# The data-scaling study beyond the default's 478 training assemblies:
#   snakemake --cores 2 scaling --configfile config/scaling_960.yaml
# A dataset of its own (results/scale1200/), large enough for 960 of its training
# assemblies; every other key is config.yaml's (3,000 optimiser steps at every size).
name: scale1200
dataset:
  n_assemblies: 1210   # 80 % of those built (about 966) is more than the largest size
scaling:
  sizes: [60, 120, 240, 480, 960]
