"""The report's file names, titles and captions.

Kept apart from the builders, which need matplotlib and trimesh, so the
workflow can list the report's outputs while it parses.
"""

# file stem -> (title, caption)
TABLES = {
    "main": ("Part assembly results (Table 2)", "Test split. Each cell: ours (paper). Chamfer in units of 1e-3, PA / SR in %. "
             "KD: Kendall's tau-b counting swaps of identical parts as correct (ours, beside the paper's KD); "
             "KD plain: the plain tau over each part's predicted vs true step (Manual-PA's), no paper number. "
             "ACD / FCD: quartiles over all simulated parts, a rollout that blew up or is missing counted as failed (inf); "
             "'executed': the same quartiles with a blown-up rollout scored on the poses it executed (often near its "
             "start, so lower). 'inf': the quartile falls among failed rollouts. "
             "Seated PA / SR (beyond the paper): a simulated part is seated when no point of it ends farther than 1 % "
             "of the assembly's longest side from the true placed part (both ways), which PA's chamfer threshold does "
             "not ensure (a plug resting on its socket counts in PA); seat dist: the median and upper quartile of that largest distance "
             "over all simulated parts, in % of the assembly's size, failed rollouts as inf. "
             "Sanity rows: model-free baselines (origin_identity: every part at the centre, unrotated; mean_pose: "
             "the mean training final pose of its family and kind), heuristic trajectory; "
             "\u2020: a learned model whose static PA does not beat the better of them (column Note). "
             "'not run': the variant was not trained or evaluated; 'n/a': the run produced no such number."),
    "targets": ("Targets of the run", "GT part order, the report's split. The claims the default run is held to, "
                "checked on this run's numbers (report/targets.py). Met: the point values meet the target. Resolved "
                "at 95 %: the run's test assemblies can tell; a threshold when AssemblyDyno's bootstrap interval over "
                "assemblies lies on one side of it (against the baseline's point value for the 3x target), a PA "
                "comparison when the paired interval of the difference over the same assemblies excludes 0, a "
                "simulated SR comparison when the exact sign test on the assemblies only one of the two assembled "
                "gives p < 0.05. One training per variant; the seeds study (target seeds) repeats the comparisons "
                "over training seeds."),
    "rollout_starts": ("Where rollouts fail: intersecting starts", "Beyond the paper. A rollout starts the moving part "
                       "at the first pose of its commanded trajectory, among the parts of earlier steps fixed at their "
                       "final poses; a start whose mesh intersects them is pushed out at once, mostly far beyond the "
                       "command, and the rollout fails. Steps: every part but the first of its assembly, all test "
                       "assemblies (a static check of the prediction, FCL on the exact meshes). Start inside: the "
                       "share of them whose start intersects an earlier part. The two causes apart: the predicted "
                       "approach (the motion from the predicted final pose back to the predicted start) started from "
                       "the true final pose among the true assembly, and the true approach started from the predicted "
                       "final pose among the predicted one; each is the share of its starts that intersect. Start gap: "
                       "quartiles of the distance from the start to the nearest earlier part, in % of the assembly's longest side, 0 for a start "
                       "that touches or intersects one. Simulated: the same share over the simulated steps, and the "
                       "share of those rollouts, from an intersecting and from a clear start, that failed (blew up, or "
                       "a pose of it is missing, non-finite or has a zero quaternion). Approach: the translation from a part's final pose back to its first; reach is "
                       "the share of the true approach the predicted one covers along the true direction (100 %: "
                       "it starts as far out as the truth), cosine the angle between them, medians over the parts "
                       "that truly move. Ground truth: the dataset's true trajectories on the simulated "
                       "assemblies (the planner's disassembly ends once the part is free)."),
    "per_category": ("Per trajectory category", "Simulation protocol: median ACD, median FCD (failed rollouts as inf) and "
                     "simulated PA, AssemblyDyno vs ManualPA and the sanity baselines; ours (paper)."),
    "loss_ablation": ("Loss ablations and sensitivity (GT part order)", "ours (paper); mACD / mFCD are the median ACD / FCD, "
                      "failed rollouts as inf; the sanity baselines below."),
    "masked_diagrams": ("Masked step diagrams (GT part order)", "Up to 2 step diagrams masked, text kept; ours (paper). "
                        "The sanity baselines read no diagram."),
    "classical_planning": ("Classical motion planning", "Share of tasks with any plan returned within the limit; "
                           "ours (paper), %. RRT / RRT-Connect: a seeded sample of test steps (classical.max_steps), "
                           "from AssemblyDyno's predicted final poses; our disassembly planner: every assembly of the "
                           "dataset, every split, from its true poses. Ours are budgets, not wall "
                           "times, so the table is the same on every machine: RRT / RRT-Connect get t x 100,000 state "
                           "validity checks for a limit of t s; our disassembly planner's row is its share planned "
                           "within its expansion budget (planning.max_expansions), the same in every column. "
                           "Wall times are in the bench tables."),
    "simulator_sanity": ("Simulator sanity checks", "Ground-truth trajectories replayed in the simulator, the friction "
                         "ablation, and physics post-processing of predicted final poses."),
    "simulator_settings": ("Simulator settings", "The simulator's most important parameters; ours beside the paper's."),
}
FIGURES = {
    "steps_pa_sr": ("PA and SR vs number of steps", "Final-pose protocol dashed, simulation solid; AssemblyDyno red, "
                    "ManualPA blue; bands: confidence intervals at metrics.ci_level (the title says which)."),
    "translation_error": ("Translation error along the trajectory", "Median translation error of AssemblyDyno's predicted "
                          "(orange) and simulated (green) trajectories; bands: 25th-75th percentiles over the parts with a "
                          "prediction (orange) and over those with a usable rollout among the simulated assemblies (green)."),
    "approach": ("How far out the predicted trajectories start", "Beyond the paper. Each dot a moving part of the test "
                 "split (GT part order): the share of its true approach (its final position back to its first) that the predicted "
                 "one covers along the true direction, against the true approach's length; red where the predicted "
                 "start intersects a part placed before it. Dashed: as far out as the truth."),
    "text_effect": ("Effect of text instructions", "Median per-part chamfer gain of AssemblyDyno over its no-text variant, "
                    "vs the no-text chamfer (log bins); the dotted line is the PA threshold."),
    "qualitative": ("Qualitative results", "Manual step diagrams above the trajectory of each step (the first report.qualitative_max_steps) "
                    "at its first, middle and last time steps: executed in the simulator where the run has "
                    "rollouts, else as predicted."),
    "friction": ("Friction ablation", "Ground-truth replays with mu = kf = 0 and with Newton's default friction, "
                 "from true and sideways-offset starts: stuck shares, sim PA / SR."),
    "training_curves": ("Training curves", "Loss terms per epoch; validation terms dashed."),
}
# written by the dataset stage; shown when present
EXTRA_TABLES = {"dataset_stats": ("Dataset statistics", "Ours beside the paper's.")}
EXTRA_FIGURES = {"dataset_stats": ("Dataset statistics", "Parts per assembly, trajectory categories, planner time, families.")}
