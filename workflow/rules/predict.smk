# Test-split predictions of one variant, standard and GT-order settings.


rule predict_variant:
    input:
        DATASET_TABLES,
        order=lambda wildcards: f"{RESULTS}/order/{ORDER_OF_VARIANT[wildcards.variant]}/order.pt",
        trajectory=f"{RESULTS}/variants/{{variant}}/trajectory.pt",
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/variants/{{variant}}/predictions.parquet",
    log:
        f"{LOGS}/predict_variant/{{variant}}.log",
    benchmark:
        f"{BENCH}/predict_variant/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=code_digest("models", "predict", "baselines/heuristic"),
        row=lambda wildcards: variant_row(wildcards.variant),
        variants=VARIANTS_FILE,
        features=f"{RESULTS}/features",
        dataset=DATASET,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant} --order-model {input.order} "
        "--trajectory-model {input.trajectory} --features {params.features} --dataset {params.dataset} "
        "--variants {params.variants} --config {params.config:q} --out {output} --threads {threads} --log {log}"
