# A tiny run for the end-to-end workflow test: a handful of assemblies, one epoch,
# four variants and the mean_pose baseline. Overrides config/config.yaml key by key (snakemake
# --configfile config/test.yaml): what it leaves out (the family weights, say) stays config.yaml's.
name: test
variants: config/variants_test.tsv

dataset:
  n_assemblies: 8
  families: [bayonet, dowel_blocks, hinge, twist_tube]
  n_points: 200
  splits: {train: 0.6, val: 0.2, test: 0.2}

bench:
  dataset_assemblies: 2

manuals:
  sizes: [224]

metrics:
  train_split_assemblies: 3   # the fit table's training side: a seeded 3 of the training split

train:
  epochs: 1
  order_epochs: 1

report:
  qualitative_assemblies: 1
  qualitative_max_steps: 3
  manual_links: 1
