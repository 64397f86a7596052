# Test-split predictions of one variant, standard and GT-order settings; the sanity
# baselines need no trained model.


def predict_model_inputs(wildcards):
    if wildcards.variant not in ORDER_OF_VARIANT:
        return {}
    return {
        "order": f"{RESULTS}/order/{ORDER_OF_VARIANT[wildcards.variant]}/order.pt",
        "trajectory": f"{RESULTS}/variants/{wildcards.variant}/trajectory.pt",
    }


def predict_model_flags(wildcards, input):
    """The model flags as a list of words: the shell command quotes each (`{params.models:q}`)."""
    if not hasattr(input, "order"):
        return []
    return ["--order-model", input.order, "--trajectory-model", input.trajectory]


rule predict_variant:
    input:
        DATASET_TABLES,
        unpack(predict_model_inputs),
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/variants/{{variant}}/predictions.parquet",
    log:
        f"{LOGS}/predict_variant/{{variant}}.log",
    benchmark:
        f"{BENCH}/predict_variant/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=stage_digest("predict"),
        row=lambda wildcards: variant_row(wildcards.variant),
        models=predict_model_flags,
        features=f"{RESULTS}/features",
        dataset=DATASET,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant:q} {params.models:q} --features {params.features:q} --dataset {params.dataset:q} "
        "--variants {VARIANTS_FILE:q} --config {params.config:q} --out {output:q} --threads {threads} --log {log:q}"
