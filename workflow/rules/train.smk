# One order model per distinct (model, modalities, masking), shared by the variants that
# agree on them, and one trajectory model per row of the config's variants table.
# train.distributed.enabled: each job runs data-parallel under torchrun on nproc GPUs
# (resources gpus = nproc; the Slurm profile's executor turns gres into --gres=gpu:nproc).

_PARALLEL = {"enabled": False, "nproc": 2, **(config.get("train", {}).get("distributed") or {})}
TRAIN_GPUS = int(_PARALLEL["nproc"]) if _PARALLEL["enabled"] else 1
TRAIN_LAUNCH = (f"torchrun --standalone --nproc_per_node {TRAIN_GPUS} --no-python assemblybench"
                if _PARALLEL["enabled"] else "assemblybench")


wildcard_constraints:
    order_key="|".join(VARIANT_OF_ORDER),


# the order models get the train keys they read, so an edit of the trajectory training
# (epochs, steps, loss_points) leaves them as they are
ORDER_TRAIN_KEYS = [k for k in config["train"] if k not in TRAJECTORY_ONLY_TRAIN_KEYS]


rule train_order:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
    output:
        model=f"{RESULTS}/order/{{order_key}}/order.pt",
        curve=f"{RESULTS}/order/{{order_key}}/order_curve.parquet",
    log:
        f"{LOGS}/train_order/{{order_key}}.log",
    benchmark:
        f"{BENCH}/train_order/{{order_key}}.tsv"
    params:
        config=stage_config("features", "model", "train", only={"train": ORDER_TRAIN_KEYS}),
        code=stage_digest("train"),
        row=lambda wildcards: order_row(wildcards.order_key),
        variant=lambda wildcards: VARIANT_OF_ORDER[wildcards.order_key],
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    priority: 1  # trainings before the short jobs: those then fill the cores beside the last ones
    resources:
        gpus=TRAIN_GPUS,
        gres=f"gpu:{TRAIN_GPUS}",
    shell:
        "{TRAIN_LAUNCH} train --model order --variant {params.variant:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --out {params.out:q} --config {params.config:q} --variants {VARIANTS_FILE:q} "
        "--threads {threads} --log {log:q}"


rule train_variant:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
    output:
        model=f"{RESULTS}/variants/{{variant}}/trajectory.pt",
        curve=f"{RESULTS}/variants/{{variant}}/trajectory_curve.parquet",
    log:
        f"{LOGS}/train_variant/{{variant}}.log",
    benchmark:
        f"{BENCH}/train_variant/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=stage_digest("train"),
        row=lambda wildcards: variant_row(wildcards.variant),
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    priority: 1  # trainings before the short jobs: those then fill the cores beside the last ones
    resources:
        gpus=TRAIN_GPUS,
        gres=f"gpu:{TRAIN_GPUS}",
    shell:
        "{TRAIN_LAUNCH} train --model trajectory --variant {wildcards.variant:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --out {params.out:q} --config {params.config:q} --variants {VARIANTS_FILE:q} "
        "--threads {threads} --log {log:q}"
