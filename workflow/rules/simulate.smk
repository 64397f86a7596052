# Newton rollouts of predicted and true trajectories (ROLLOUTS tables).


rule simulate_rollouts:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{{variant}}/predictions.parquet",
    output:
        f"{RESULTS}/variants/{{variant}}/rollouts_{{setting}}.parquet",
    log:
        f"{LOGS}/simulate_rollouts/{{variant}}/{{setting}}.log",
    benchmark:
        f"{BENCH}/simulate_rollouts/{{variant}}/{{setting}}.tsv"
    params:
        config=stage_config("sim"),
        code=stage_digest("simulate"),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench simulate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--setting {wildcards.setting:q} --out {output:q} --config {params.config:q} --workers {threads} --log {log:q}"


rule simulate_ground_truth:
    input:
        DATASET_TABLES,
    output:
        f"{RESULTS}/simulation/ground_truth.parquet",
    log:
        f"{LOGS}/simulate_ground_truth.log",
    benchmark:
        f"{BENCH}/simulate_ground_truth.tsv"
    params:
        config=stage_config("sim"),
        code=stage_digest("simulate-gt"),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench simulate-gt --dataset {params.dataset:q} --out {output:q} --config {params.config:q} --workers {threads} --log {log:q}"
