# Speed measurements (not part of the default target: run `snakemake --cores 2 bench`).


rule bench_dataset:
    output:
        table=f"{RESULTS}/bench/dataset.md",
        csv=f"{RESULTS}/bench/dataset.csv",
    log:
        f"{LOGS}/bench_dataset.log",
    benchmark:
        f"{BENCH}/bench_dataset.tsv"
    params:
        config=stage_config("dataset", "planner", "trajectory"),
        code=stage_digest("bench-dataset"),
        n=config["bench"]["dataset_assemblies"],
    threads: 2
    shell:
        "assemblybench bench-dataset --config {params.config:q} --n {params.n:q} --workers {threads} "
        "--out {output.table:q} --log {log:q}"


rule bench_render:
    output:
        table=f"{RESULTS}/bench/render.md",
        csv=f"{RESULTS}/bench/render.csv",
    log:
        f"{LOGS}/bench_render.log",
    benchmark:
        f"{BENCH}/bench_render.tsv"
    params:
        config=stage_config("bench"),
        code=stage_digest("bench-render"),
    shell:
        "assemblybench bench-render --config {params.config:q} --out {output.table:q} --log {log:q}"


rule bench_rollouts:
    input:
        DATASET_TABLES,
    output:
        table=f"{RESULTS}/bench/rollouts.md",
        csv=f"{RESULTS}/bench/rollouts.csv",
    log:
        f"{LOGS}/bench_rollouts.log",
    benchmark:
        f"{BENCH}/bench_rollouts.tsv"
    params:
        config=stage_config("bench", "sim"),
        code=stage_digest("bench-rollouts"),
        dataset=DATASET,
    shell:
        "assemblybench bench-rollouts --dataset {params.dataset:q} --config {params.config:q} --out {output.table:q} --log {log:q}"


rule bench_training:
    output:
        table=f"{RESULTS}/bench/training.md",
        csv=f"{RESULTS}/bench/training.csv",
    log:
        f"{LOGS}/bench_training.log",
    benchmark:
        f"{BENCH}/bench_training.tsv"
    params:
        config=stage_config("model", "train", only={"features": ("pca_channels",)}),
        code=stage_digest("bench-training"),
    threads: 2
    shell:
        "assemblybench bench-training --config {params.config:q} --threads {threads} --out {output.table:q} --log {log:q}"


rule bench:
    input:
        rules.bench_dataset.output.table,
        rules.bench_render.output.table,
        rules.bench_rollouts.output.table,
        rules.bench_training.output.table,
