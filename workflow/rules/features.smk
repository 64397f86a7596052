# Frozen per-step features (difference-image patch tokens, text embeddings), cached once.


rule features_encode:
    input:
        DATASET_TABLES,
        steps=f"{RESULTS}/manuals/steps.parquet",
        cameras=f"{RESULTS}/manuals/camera_ranking.parquet",
    output:
        index=f"{RESULTS}/features/index.parquet",
        projection=f"{RESULTS}/features/token_pca.pt",
    log:
        f"{LOGS}/features_encode.log",
    benchmark:
        f"{BENCH}/features_encode.tsv"
    params:
        # of the training, only the device the encoders run on: editing the training does not encode again
        config=stage_config("features", only={"train": ("device",)}),
        code=stage_digest("features"),
        dataset=DATASET,
        manuals=f"{RESULTS}/manuals",
        out=f"{RESULTS}/features",
        up_axis=config["manuals"]["up_axis"],
    threads: 2
    shell:
        "assemblybench features --dataset {params.dataset:q} --manuals {params.manuals:q} --out {params.out:q} "
        "--up-axis {params.up_axis:q} --config {params.config:q} --threads {threads} --log {log:q}"
