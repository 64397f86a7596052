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
        code=code_digest("geometry", "planning", "io", "dataset", "benchmarks"),
        n=config["bench"]["dataset_assemblies"],
    threads: 2
    shell:
        "assemblybench bench-dataset --config {params.config:q} --n {params.n} --workers {threads} "
        "--out {output.table} 2>&1 | tee {log}"


rule bench:
    input:
        rules.bench_dataset.output.table,
