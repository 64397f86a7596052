# Classical motion planning (OMPL RRT, RRT-Connect) from AssemblyDyno's predicted
# final poses, beside our planner's share planned within its expansion budget (the appendix
# table of classical planners).
# Its table is one of REPORT_EXTRA_INPUTS (rules/common.smk).


def classical_predictions(wildcards):
    if CLASSICAL_VARIANT not in VARIANT_NAMES:
        raise ValueError(f"rule classical_planning plans from the predictions of the variant {CLASSICAL_VARIANT!r}, "
                         f"which {VARIANTS_FILE} has no row for; add that row to run the classical planners "
                         "(without it the report lists the classical table as not run)")
    return f"{RESULTS}/variants/{CLASSICAL_VARIANT}/predictions.parquet"


rule classical_planning:
    input:
        DATASET_TABLES,
        predictions=classical_predictions,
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
        "assemblybench classical --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--out {output.success:q} --steps-out {output.steps:q} --config {params.config:q} --log {log:q}"
