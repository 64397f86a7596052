# Classical motion planning (OMPL RRT, RRT-Connect) from AssemblyDyno's predicted
# final poses, beside our planner's times (the appendix table of classical planners).
# Its table is one of REPORT_EXTRA_INPUTS (rules/common.smk).


rule classical_planning:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/assemblydyno/predictions.parquet",
    output:
        success=CLASSICAL_TABLE,
        steps=f"{RESULTS}/classical/steps.parquet",
    log:
        f"{LOGS}/classical_planning.log",
    benchmark:
        f"{BENCH}/classical_planning.tsv"
    params:
        config=stage_config("classical"),
        code=stage_digest("classical"),
        dataset=DATASET,
    shell:
        "assemblybench classical --dataset {params.dataset} --predictions {input.predictions} "
        "--out {output.success} --steps-out {output.steps} --config {params.config:q} --log {log}"
