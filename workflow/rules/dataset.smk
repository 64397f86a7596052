# The files of every import folder are inputs: a mesh repaired (or added) in place rebuilds
# the dataset, and the build's cache re-imports the folders whose files changed.
rule dataset_build:
    input:
        imports=lambda wildcards: import_files(config["dataset"]["imports"]),
    output:
        DATASET_TABLES,
    log:
        f"{LOGS}/dataset_build.log",
    benchmark:
        f"{BENCH}/dataset_build.tsv"
    params:
        config=stage_config("dataset", "planner", "trajectory"),
        code=stage_digest("dataset"),
        out=DATASET,
    threads: config["dataset"]["workers"]
    shell:
        "assemblybench dataset --config {params.config:q} --workers {threads} --out {params.out:q} --log {log:q}"


rule dataset_stats:
    input:
        DATASET_TABLES,
    output:
        table=f"{RESULTS}/tables/dataset_stats.md",
        csv=f"{RESULTS}/tables/dataset_stats.csv",
        figure=f"{RESULTS}/figures/dataset_stats.png",
        pdf=f"{RESULTS}/figures/dataset_stats.pdf",
    log:
        f"{LOGS}/dataset_stats.log",
    benchmark:
        f"{BENCH}/dataset_stats.tsv"
    params:
        code=stage_digest("dataset-stats"),
        dataset=DATASET,
    shell:
        "assemblybench dataset-stats --dataset {params.dataset:q} --table {output.table:q} --csv {output.csv:q} "
        "--figure {output.figure:q} --log {log:q}"
