# The main comparison over training seeds (target `seeds`, not in the default run): the
# trajectory models of seeds.variants trained again with each of seeds.train_seeds, predicted,
# simulated and evaluated in seeds.setting like the default run's; the default run's own models
# are the top-level seed's. A seed changes every random draw of the training (the train stage's
# top-level seed); prediction and evaluation keep the default's seed, so every model sees the
# same test inputs, and the order model is the default run's (the GT-order setting ignores it).
# With seeds.sim_assemblies other than sim.max_assemblies, every seed (the top-level one too,
# from the default run's predictions) is simulated and evaluated on that subset in seeds/.

SEEDS = config["seeds"]
BASE_SEED = int(config["seed"])
SEEDS_OWN_SIM = SEEDS.get("sim_assemblies") is not None and SEEDS["sim_assemblies"] != config["sim"]["max_assemblies"]
SEEDS_SIM = {**config["sim"], "max_assemblies": SEEDS["sim_assemblies"]} if SEEDS_OWN_SIM else config["sim"]


def seeds_problem():
    """What is wrong with the seeds section for this variants table, or None. Checked when the
    target is planned, not when the workflow is parsed: a config whose table lacks these
    variants (a test or smoke config) runs everything else."""
    unknown = [v for v in SEEDS["variants"] if v not in VARIANTS or not VARIANTS[v].learned]
    if unknown:
        return f"config seeds.variants: {unknown} are not learned variants of {VARIANTS_FILE}"
    if SEEDS["reference"] not in SEEDS["variants"]:
        return f"config seeds.reference: {SEEDS['reference']!r} is not one of seeds.variants {SEEDS['variants']}"
    if BASE_SEED in SEEDS["train_seeds"] or len(set(SEEDS["train_seeds"])) != len(SEEDS["train_seeds"]):
        return (f"config seeds.train_seeds {SEEDS['train_seeds']}: give each seed once and leave out the "
                f"top-level seed ({BASE_SEED}), whose models are the default run's")
    return None


wildcard_constraints:
    train_seed=r"\d+",


def seed_predictions(wildcards):
    """The predictions of one (variant, seed): the default run's for the top-level seed."""
    if int(wildcards.train_seed) == BASE_SEED:
        return f"{RESULTS}/variants/{wildcards.variant}/predictions.parquet"
    return f"{RESULTS}/seeds/{wildcards.variant}/seed{wildcards.train_seed}/predictions.parquet"


def seed_train_config(wildcards):
    """The train stage's config with the seed of this training."""
    return json.dumps({"seed": int(wildcards.train_seed), "features": config["features"], "model": config["model"],
                       "train": config["train"]}, sort_keys=True)


rule seeds_train:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
    output:
        model=f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/trajectory.pt",
        curve=f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/trajectory_curve.parquet",
    log:
        f"{LOGS}/seeds_train/{{variant}}_seed{{train_seed}}.log",
    benchmark:
        f"{BENCH}/seeds_train/{{variant}}_seed{{train_seed}}.tsv"
    params:
        config=seed_train_config,
        code=stage_digest("train"),
        row=lambda wildcards: variant_row(wildcards.variant),
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    priority: 1  # as train_variant: trainings before the short jobs
    resources:
        gpus=TRAIN_GPUS,
        gres=f"gpu:{TRAIN_GPUS}",
    shell:
        "{TRAIN_LAUNCH} train --model trajectory --variant {wildcards.variant:q} --features {params.features:q} "
        "--dataset {params.dataset:q} --out {params.out:q} --config {params.config:q} --variants {VARIANTS_FILE:q} "
        "--threads {threads} --log {log:q}"


rule seeds_predict:
    input:
        DATASET_TABLES,
        order=lambda wildcards: f"{RESULTS}/order/{ORDER_OF_VARIANT[wildcards.variant]}/order.pt",
        trajectory=f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/trajectory.pt",
        features=f"{RESULTS}/features/index.parquet",
    output:
        f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/predictions.parquet",
    log:
        f"{LOGS}/seeds_predict/{{variant}}_seed{{train_seed}}.log",
    benchmark:
        f"{BENCH}/seeds_predict/{{variant}}_seed{{train_seed}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=stage_digest("predict"),
        row=lambda wildcards: variant_row(wildcards.variant),
        features=f"{RESULTS}/features",
        dataset=DATASET,
    threads: 1
    shell:
        "assemblybench predict --variant {wildcards.variant:q} --order-model {input.order:q} --trajectory-model "
        "{input.trajectory:q} --features {params.features:q} --dataset {params.dataset:q} --variants {VARIANTS_FILE:q} "
        "--config {params.config:q} --out {output:q} --threads {threads} --log {log:q}"


rule seeds_simulate:
    input:
        DATASET_TABLES,
        predictions=seed_predictions,
    output:
        f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/rollouts_{{setting}}.parquet",
    log:
        f"{LOGS}/seeds_simulate/{{variant}}_seed{{train_seed}}_{{setting}}.log",
    benchmark:
        f"{BENCH}/seeds_simulate/{{variant}}_seed{{train_seed}}_{{setting}}.tsv"
    params:
        config=stage_config("sim", sim=SEEDS_SIM),
        code=stage_digest("simulate"),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench simulate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--setting {wildcards.setting:q} --out {output:q} --config {params.config:q} --workers {threads} --log {log:q}"


def seeds_evaluate_inputs(wildcards):
    """Predictions, and the rollouts where the variants table simulates this setting."""
    folder = f"{RESULTS}/seeds/{wildcards.variant}/seed{wildcards.train_seed}"
    inputs = {"predictions": seed_predictions(wildcards)}
    if is_simulated(wildcards.variant, wildcards.setting):
        inputs["rollouts"] = f"{folder}/rollouts_{wildcards.setting}.parquet"
    return inputs


rule seeds_evaluate:
    input:
        unpack(seeds_evaluate_inputs),
        dataset=DATASET_TABLES,
    output:
        metrics=f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/metrics_{{setting}}.parquet",
        failures=f"{RESULTS}/seeds/{{variant}}/seed{{train_seed}}/failures_{{setting}}.parquet",
    log:
        f"{LOGS}/seeds_evaluate/{{variant}}_seed{{train_seed}}_{{setting}}.log",
    benchmark:
        f"{BENCH}/seeds_evaluate/{{variant}}_seed{{train_seed}}_{{setting}}.tsv"
    params:
        config=stage_config("metrics", sim_subset=True, sim=SEEDS_SIM),
        code=stage_digest("evaluate"),
        dataset=DATASET,
        rollouts=lambda wildcards, input: ["--rollouts", input.rollouts] if hasattr(input, "rollouts") else [],
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "{params.rollouts:q} --variant {wildcards.variant:q} --setting {wildcards.setting:q} "
        "--out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


def seed_metrics(variant, seed):
    """The METRICS table of one (variant, seed): the default run's for the top-level seed, unless
    the study simulates its own subset."""
    if seed == BASE_SEED and not SEEDS_OWN_SIM:
        return f"{RESULTS}/metrics/{variant}/{SEEDS['setting']}.parquet"
    return f"{RESULTS}/seeds/{variant}/seed{seed}/metrics_{SEEDS['setting']}.parquet"


SEED_RUNS = [(s, v) for v in SEEDS["variants"] for s in [BASE_SEED, *SEEDS["train_seeds"]]]


def seeds_table_inputs(wildcards):
    problem = seeds_problem()
    if problem:
        raise ValueError(problem)
    return [seed_metrics(v, s) for s, v in SEED_RUNS]


rule seeds_table:
    input:
        runs=seeds_table_inputs,
    output:
        md=f"{RESULTS}/tables/seeds.md",
        csv=f"{RESULTS}/tables/seeds.csv",
        summary=f"{RESULTS}/tables/seeds_summary.csv",
        pairs=f"{RESULTS}/tables/seeds_pairs.csv",
        png=f"{RESULTS}/figures/seeds.png",
        pdf=f"{RESULTS}/figures/seeds.pdf",
    log:
        f"{LOGS}/report/seeds_table.log",
    benchmark:
        f"{BENCH}/report/seeds_table.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("seeds-table"),
        runs=lambda wildcards, input: [f"{s}:{v}={p}" for (s, v), p in zip(SEED_RUNS, input.runs)],
        reference=SEEDS["reference"],
        setting=SEEDS["setting"],
        figure=lambda wildcards, output: os.path.splitext(output.png)[0],
    shell:
        "assemblybench seeds-table --run {params.runs:q} --reference {params.reference:q} --setting {params.setting:q} "
        "--out-md {output.md:q} --out-csv {output.csv:q} --figure {params.figure:q} --config {params.config:q} "
        "--log {log:q}"


rule seeds:
    input:
        rules.seeds_table.output,
