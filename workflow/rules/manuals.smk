# Instruction manuals: line-art diagrams, camera choice, part names, step texts, pages.
# The diagrams (<manuals>/diagrams/) and pages (<manuals>/pages/) are written beside
# the tables; steps.parquet names every diagram. They are not declared as outputs so
# that a failed run keeps them and the per-assembly cache (<manuals>/cache/) resumes.

MANUALS = f"{RESULTS}/manuals"
MANUALS_TABLES = [f"{MANUALS}/{t}.parquet" for t in ("steps", "part_names", "camera_ranking", "rejects")]


rule manuals_render:
    input:
        DATASET_TABLES,
    output:
        MANUALS_TABLES,
    log:
        f"{LOGS}/manuals_render.log",
    benchmark:
        f"{BENCH}/manuals_render.tsv"
    threads: config["manuals"].get("workers", 1)
    params:
        config=stage_config("manuals"),
        code=stage_digest("manuals"),
        dataset=DATASET,
        out=MANUALS,
    shell:
        "assemblybench manuals --dataset {params.dataset:q} --out {params.out:q} --config {params.config:q}"
        " --workers {threads} --log {log:q}"
