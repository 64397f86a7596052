# The simulator experiments of the appendix: the friction ablation (true
# trajectories replayed with and without friction, from true and from offset
# starts, all at sim_experiments.friction_thickness) and the physics
# post-processing of predicted final poses. Their tables are REPORT_EXTRA_INPUTS
# (rules/common.smk).

POSTPROCESS_VARIANT = config["sim_experiments"]["postprocess_variant"]
POSTPROCESS_SETTING = config["sim_experiments"]["postprocess_setting"]
FRICTION_ARMS = {  # arm -> rollouts of the true trajectories
    "no_friction": f"{RESULTS}/simulation/ground_truth_no_friction.parquet",
    "friction": f"{RESULTS}/simulation/ground_truth_friction.parquet",
    "no_friction_offset": f"{RESULTS}/simulation/ground_truth_no_friction_offset.parquet",
    "friction_offset": f"{RESULTS}/simulation/ground_truth_friction_offset.parquet",
}


def _arm_flags(arm):
    """The arm's flags as a list of words (the shell command quotes each)."""
    return [flag for flag, on in (("--friction", arm.startswith("friction")), ("--offset", arm.endswith("_offset"))) if on]


rule simulate_gt_arm:
    input:
        DATASET_TABLES,
    output:
        f"{RESULTS}/simulation/ground_truth_{{arm}}.parquet",
    wildcard_constraints:
        arm="no_friction|friction|no_friction_offset|friction_offset",
    log:
        f"{LOGS}/simulate_gt_arm/{{arm}}.log",
    benchmark:
        f"{BENCH}/simulate_gt_arm/{{arm}}.tsv"
    params:
        config=stage_config("sim", "sim_experiments"),  # the arms' margin and offset live in sim_experiments
        code=stage_digest("simulate-gt-arm"),
        flags=lambda wildcards: _arm_flags(wildcards.arm),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench simulate-gt-arm --dataset {params.dataset:q} --out {output:q} {params.flags:q} "
        "--config {params.config:q} --workers {threads} --log {log:q}"


rule friction_ablation:
    input:
        DATASET_TABLES,
        **FRICTION_ARMS,
    output:
        FRICTION_TABLE,
    log:
        f"{LOGS}/friction_ablation.log",
    benchmark:
        f"{BENCH}/friction_ablation.tsv"
    params:
        config=stage_config("sim", "metrics", "sim_experiments"),
        code=stage_digest("friction-table"),
        dataset=DATASET,
        arms=lambda wildcards, input: [w for arm in FRICTION_ARMS for w in (f"--{arm.replace('_', '-')}", input[arm])],
    shell:
        "assemblybench friction-table --dataset {params.dataset:q} {params.arms:q} --out {output:q} "
        "--config {params.config:q} --log {log:q}"


rule physics_postprocess:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{POSTPROCESS_VARIANT}/predictions.parquet",
    output:
        table=POSTPROCESS_TABLE,
        poses=f"{RESULTS}/simulation/postprocessed_{POSTPROCESS_VARIANT}_{POSTPROCESS_SETTING}.parquet",
    log:
        f"{LOGS}/physics_postprocess.log",
    benchmark:
        f"{BENCH}/physics_postprocess.tsv"
    params:
        config=stage_config("sim", "metrics", "sim_experiments"),
        code=stage_digest("postprocess"),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench postprocess --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--variant {POSTPROCESS_VARIANT:q} --setting {POSTPROCESS_SETTING:q} --out {output.table:q} "
        "--poses-out {output.poses:q} --config {params.config:q} --workers {threads} --log {log:q}"
