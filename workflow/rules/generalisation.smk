# Fit versus generalisation (every variant's static metrics on the training split beside
# the test split) and the data-scaling study (target `scaling`: models trained on nested
# subsets of the training split, the same number of optimiser steps each).

SCALING = config["scaling"]


wildcard_constraints:
    n_train=r"\d+",


TRAIN_SPLIT_ASSEMBLIES = config["metrics"]["train_split_assemblies"]


def train_split_config():
    """The metrics section with (a seeded subset of) the training split evaluated instead of the test split."""
    metrics = {**config["metrics"], "split": "train", "max_assemblies": TRAIN_SPLIT_ASSEMBLIES}
    return json.dumps({"seed": config["seed"], "metrics": metrics}, sort_keys=True)


rule predict_train_split:
    input:
        DATASET_TABLES,
        unpack(predict_model_inputs),
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/variants/{{variant}}/predictions_train.parquet",
    log:
        f"{LOGS}/predict_train_split/{{variant}}.log",
    benchmark:
        f"{BENCH}/predict_train_split/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=stage_digest("predict"),
        row=lambda wildcards: variant_row(wildcards.variant),
        models=predict_model_flags,
        features=f"{RESULTS}/features",
        dataset=DATASET,
        n_assemblies=TRAIN_SPLIT_ASSEMBLIES,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant:q} {params.models:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --variants {VARIANTS_FILE:q} --split train --config {params.config:q} "
        "--max-assemblies {params.n_assemblies:q} --out {output:q} --threads {threads} --log {log:q}"


rule evaluate_train_split:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{{variant}}/predictions_train.parquet",
    output:
        metrics=f"{RESULTS}/metrics/{{variant}}/train_split/gt_order.parquet",
        failures=f"{RESULTS}/metrics/{{variant}}/train_split/gt_order_failures.parquet",
    log:
        f"{LOGS}/evaluate_train_split/{{variant}}.log",
    benchmark:
        f"{BENCH}/evaluate_train_split/{{variant}}.tsv"
    params:
        config=train_split_config(),
        code=stage_digest("evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} --variant {wildcards.variant:q} "
        "--setting gt_order --out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


rule evaluate_static:
    """Static metrics of the test predictions, without rollouts (the scaling study's baselines)."""
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{{variant}}/predictions.parquet",
    output:
        metrics=f"{RESULTS}/metrics/{{variant}}/static/gt_order.parquet",
        failures=f"{RESULTS}/metrics/{{variant}}/static/gt_order_failures.parquet",
    log:
        f"{LOGS}/evaluate_static/{{variant}}.log",
    benchmark:
        f"{BENCH}/evaluate_static/{{variant}}.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} --variant {wildcards.variant:q} "
        "--setting gt_order --out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


rule fit_table:
    input:
        train=[f"{RESULTS}/metrics/{v}/train_split/gt_order.parquet" for v in VARIANT_NAMES],
        test=[f"{RESULTS}/metrics/{v}/gt_order.parquet" for v in VARIANT_NAMES],
    output:
        md=f"{RESULTS}/tables/fit_generalisation.md",
        csv=f"{RESULTS}/tables/fit_generalisation.csv",
    log:
        f"{LOGS}/report/fit_table.log",
    benchmark:
        f"{BENCH}/report/fit_table.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("fit-table"),
        train=lambda wildcards, input: [f"{v}={p}" for v, p in zip(VARIANT_NAMES, input.train)],
        test=lambda wildcards, input: [f"{v}={p}" for v, p in zip(VARIANT_NAMES, input.test)],
    shell:
        "assemblybench fit-table --train {params.train:q} --test {params.test:q} --out-md {output.md:q} "
        "--out-csv {output.csv:q} --config {params.config:q} --log {log:q}"


def scaling_train_config(wildcards):
    train = {**config["train"], "n_train": int(wildcards.n_train), "steps": int(SCALING["steps"])}
    return json.dumps({"seed": config["seed"], "features": config["features"], "model": config["model"],
                       "train": train}, sort_keys=True)


rule scaling_train:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
    output:
        model=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/trajectory.pt",
        curve=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/trajectory_curve.parquet",
    log:
        f"{LOGS}/scaling_train/{{variant}}_n{{n_train}}.log",
    benchmark:
        f"{BENCH}/scaling_train/{{variant}}_n{{n_train}}.tsv"
    params:
        config=scaling_train_config,
        code=stage_digest("train"),
        row=lambda wildcards: variant_row(wildcards.variant),
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    resources:
        gpus=TRAIN_GPUS,
        gres=f"gpu:{TRAIN_GPUS}",
    shell:
        "{TRAIN_LAUNCH} train --model trajectory --variant {wildcards.variant:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --out {params.out:q} --config {params.config:q} --variants {VARIANTS_FILE:q} "
        "--threads {threads} --log {log:q}"


rule scaling_predict:
    input:
        DATASET_TABLES,
        order=lambda wildcards: f"{RESULTS}/order/{ORDER_OF_VARIANT[wildcards.variant]}/order.pt",
        trajectory=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/trajectory.pt",
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/predictions.parquet",
    log:
        f"{LOGS}/scaling_predict/{{variant}}_n{{n_train}}.log",
    benchmark:
        f"{BENCH}/scaling_predict/{{variant}}_n{{n_train}}.tsv"
    params:
        config=scaling_train_config,
        code=stage_digest("predict"),
        features=f"{RESULTS}/features",
        dataset=DATASET,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant:q} --order-model {input.order:q} --trajectory-model "
        "{input.trajectory:q} --features {params.features:q} --dataset {params.dataset:q} --variants {VARIANTS_FILE:q} "
        "--config {params.config:q} --out {output:q} --threads {threads} --log {log:q}"


rule scaling_evaluate:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/predictions.parquet",
    output:
        metrics=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/metrics.parquet",
        failures=f"{RESULTS}/scaling/{{variant}}/n{{n_train}}/failures.parquet",
    log:
        f"{LOGS}/scaling_evaluate/{{variant}}_n{{n_train}}.log",
    benchmark:
        f"{BENCH}/scaling_evaluate/{{variant}}_n{{n_train}}.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} --variant {wildcards.variant:q} "
        "--setting gt_order --out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


SCALING_RUNS = [(n, v) for v in SCALING["variants"] for n in SCALING["sizes"]]


rule scaling_table:
    input:
        runs=[f"{RESULTS}/scaling/{v}/n{n}/metrics.parquet" for n, v in SCALING_RUNS],
        baselines=[f"{RESULTS}/metrics/{b}/static/gt_order.parquet" for b in SCALING["baselines"]],
    output:
        csv=f"{RESULTS}/tables/data_scaling.csv",
        png=f"{RESULTS}/figures/data_scaling.png",
        pdf=f"{RESULTS}/figures/data_scaling.pdf",
    log:
        f"{LOGS}/report/scaling_table.log",
    benchmark:
        f"{BENCH}/report/scaling_table.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("scaling-table"),
        runs=lambda wildcards, input: [f"{n}:{v}={p}" for (n, v), p in zip(SCALING_RUNS, input.runs)],
        baselines=lambda wildcards, input: [f"{b}={p}" for b, p in zip(SCALING["baselines"], input.baselines)],
        figure=lambda wildcards, output: os.path.splitext(output.png)[0],
    shell:
        "assemblybench scaling-table --run {params.runs:q} --baseline {params.baselines:q} --out-csv {output.csv:q} "
        "--figure {params.figure:q} --config {params.config:q} --log {log:q}"


rule scaling:
    input:
        rules.scaling_table.output,
