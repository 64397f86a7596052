# Instruction manuals: line-art diagrams, camera choice, part names, step texts, pages.

MANUALS = f"{RESULTS}/manuals"
MANUALS_TABLES = [f"{MANUALS}/{t}.parquet" for t in ("steps", "part_names", "camera_ranking", "rejects")]


rule manuals_render:
    input:
        DATASET_TABLES,
    output:
        MANUALS_TABLES,
        diagrams=directory(f"{MANUALS}/diagrams"),
        pages=directory(f"{MANUALS}/pages"),
    log:
        f"{LOGS}/manuals_render.log",
    benchmark:
        f"{BENCH}/manuals_render.tsv"
    params:
        config=stage_config("manuals"),
        code=code_digest("manuals", "io"),
        dataset=DATASET,
        out=MANUALS,
    shell:
        "assemblybench manuals --dataset {params.dataset} --out {params.out} --config {params.config:q} "
        "--no-progress > {log} 2>&1"
