# Static metrics of every variant on the validation split (target `validation`, not in the
# default run). A choice of the default (a loss weight, the epochs) is made on these, never
# on the test split: `snakemake --cores 2 validation` after the default run costs a
# prediction and an evaluation per variant, no training.


def val_split_config():
    """The metrics section with the whole validation split evaluated instead of the test split."""
    metrics = {**config["metrics"], "split": "val", "max_assemblies": 0}
    return json.dumps({"seed": config["seed"], "metrics": metrics}, sort_keys=True)


rule predict_val_split:
    input:
        DATASET_TABLES,
        unpack(predict_model_inputs),
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/variants/{{variant}}/predictions_val.parquet",
    log:
        f"{LOGS}/predict_val_split/{{variant}}.log",
    benchmark:
        f"{BENCH}/predict_val_split/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=stage_digest("predict"),
        row=lambda wildcards: variant_row(wildcards.variant),
        models=predict_model_flags,
        features=f"{RESULTS}/features",
        dataset=DATASET,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant:q} {params.models:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --variants {VARIANTS_FILE:q} --split val --config {params.config:q} "
        "--out {output:q} --threads {threads} --log {log:q}"


rule evaluate_val_split:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{{variant}}/predictions_val.parquet",
    output:
        metrics=f"{RESULTS}/metrics/{{variant}}/val_split/gt_order.parquet",
        failures=f"{RESULTS}/metrics/{{variant}}/val_split/gt_order_failures.parquet",
    log:
        f"{LOGS}/evaluate_val_split/{{variant}}.log",
    benchmark:
        f"{BENCH}/evaluate_val_split/{{variant}}.tsv"
    params:
        config=val_split_config(),
        code=stage_digest("evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} --variant {wildcards.variant:q} "
        "--setting gt_order --out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


rule validation_table:
    input:
        [f"{RESULTS}/metrics/{v}/val_split/gt_order.parquet" for v in VARIANT_NAMES],
    output:
        md=f"{RESULTS}/tables/validation.md",
        csv=f"{RESULTS}/tables/validation.csv",
    log:
        f"{LOGS}/report/validation_table.log",
    benchmark:
        f"{BENCH}/report/validation_table.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("validation-table"),
        runs=lambda wildcards, input: [f"{v}={p}" for v, p in zip(VARIANT_NAMES, input)],
    shell:
        "assemblybench validation-table --metrics {params.runs:q} --out-md {output.md:q} --out-csv {output.csv:q} "
        "--config {params.config:q} --log {log:q}"


rule validation:
    input:
        rules.validation_table.output,
