$schema: "https://json-schema.org/draft/2020-12/schema"
description: AssemblyBench workflow configuration. Every key is typed, defaulted and described.
type: object
properties:
  name:
    type: string
    pattern: "^[A-Za-z0-9_-]+$"
    default: default
    description: Name of this configuration; results go to results/<name>/.
  seed:
    type: integer
    default: 0
    description: Seed for everything random (generation, splits, sampling, training).

  dataset:
    type: object
    default: {}
    description: Procedural assemblies, real-data imports, point clouds and splits.
    properties:
      n_assemblies:
        type: integer
        minimum: 0
        default: 60
        description: Number of procedural assemblies to generate.
      families:
        type: array
        items: {type: string}
        default: []
        description: Procedural families to draw from; empty means all, with equal weights.
      imports:
        type: array
        default: []
        description: Real assembly folders to import (Assemble-Them-All, ASAP or AutoMate layout).
        items:
          type: object
          required: [path]
          properties:
            path: {type: string, description: "Folder of one assembly, or a folder of such folders."}
            format: {type: string, enum: [auto, ata, asap, automate], default: auto, description: "Folder layout; auto detects it."}
            length_unit: {type: number, exclusiveMinimum: 0, description: "Metres per file unit; default per format (AutoMate 1, ASAP 0.01, ATA rescaled)."}
      n_points:
        type: integer
        minimum: 16
        default: 1000
        description: Surface points sampled per part (area-weighted, canonical frame).
      trajectory_steps:
        type: integer
        minimum: 2
        default: 12
        description: Poses per part trajectory (the paper's T).
      splits:
        type: object
        default: {train: 0.8, val: 0.1, test: 0.1}
        description: Fractions of assemblies per split; must sum to 1.
        properties:
          train: {type: number, minimum: 0, maximum: 1}
          val: {type: number, minimum: 0, maximum: 1}
          test: {type: number, minimum: 0, maximum: 1}
        required: [train, val, test]
      max_overlap:
        type: number
        minimum: 0
        default: 0.01
        description: Reject an assembly whose two parts intersect by more than this share of the smaller part's volume.
      workers:
        type: integer
        minimum: 1
        default: 2
        description: Processes used to generate and plan assemblies.

  bench:
    type: object
    default: {}
    description: Sizes of the speed measurements run by `snakemake bench`.
    properties:
      dataset_assemblies:
        type: integer
        minimum: 1
        default: 12
        description: Fresh assemblies generated and planned to measure throughput.

  metrics:
    type: object
    default: {}
    additionalProperties: false
    description: Static and simulated metrics (KD, SCD, PA, SR, ACD, FCD), all in normalised units (assembly scale).
    properties:
      split:
        type: [string, "null"]
        default: test
        description: Split whose assemblies are evaluated; null evaluates every assembly.
      pa_threshold:
        type: number
        exclusiveMinimum: 0
        default: 0.01
        description: A part is correct when its chamfer distance (normalised units) is at most this (Manual-PA).
      match_identical_parts:
        type: boolean
        default: true
        description: Match parts of one identical-part group (Hungarian on chamfer) before PA, SR, ACD, FCD and KD.
      match_clamp:
        type: number
        exclusiveMinimum: 0
        default: 1.0
        description: Matching cost is min(chamfer, match_clamp), as in Manual-PA.
      quartiles:
        type: array
        items: {type: number, minimum: 0, maximum: 1}
        default: [0.25, 0.5, 0.75]
        description: Quantiles reported for ACD, FCD and the per-frame translation error.
      step_bin_edges:
        type: array
        items: {type: integer, minimum: 2}
        default: [2, 3, 4, 5, 6, 8, 10, 13, 17]
        description: Lower edges of the number-of-steps bins for PA and SR vs number of steps; the last bin is open.
      ci_level:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
        description: Confidence level of the intervals (bootstrap for PA, Wilson for SR).
      bootstrap_resamples:
        type: integer
        minimum: 10
        default: 1000
        description: Bootstrap resamples of assemblies for the PA interval of each step bin.
      text_effect_bins:
        type: integer
        minimum: 1
        default: 10
        description: Log-spaced bins of the no-text part chamfer in the text-effect data.
