# Metrics of every variant in both settings, the simulator's sanity check on the
# ground truth, and the text-effect data.


def evaluate_inputs(wildcards):
    """Predictions, and the rollouts where the variants table simulates this setting."""
    inputs = {"predictions": f"{RESULTS}/variants/{wildcards.variant}/predictions.parquet"}
    if is_simulated(wildcards.variant, wildcards.setting):
        inputs["rollouts"] = f"{RESULTS}/variants/{wildcards.variant}/rollouts_{wildcards.setting}.parquet"
    return inputs


rule evaluate_variant:
    input:
        unpack(evaluate_inputs),
        dataset=DATASET_TABLES,
    output:
        metrics=f"{RESULTS}/metrics/{{variant}}/{{setting}}.parquet",
        failures=f"{RESULTS}/metrics/{{variant}}/{{setting}}_failures.parquet",
    log:
        f"{LOGS}/evaluate/{{variant}}_{{setting}}.log",
    benchmark:
        f"{BENCH}/evaluate/{{variant}}_{{setting}}.tsv"
    params:
        config=stage_config("metrics", sim_subset=True),  # simulated metrics over the simulated subset
        code=stage_digest("evaluate"),
        dataset=DATASET,
        rollouts=lambda wildcards, input: ["--rollouts", input.rollouts] if hasattr(input, "rollouts") else [],
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "{params.rollouts:q} --variant {wildcards.variant:q} --setting {wildcards.setting:q} "
        "--out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


rule evaluate_gt_sim:
    input:
        dataset=DATASET_TABLES,
        rollouts=f"{RESULTS}/simulation/ground_truth.parquet",
    output:
        metrics=f"{RESULTS}/metrics/ground_truth_sim.parquet",
        exceptions=f"{RESULTS}/tables/ground_truth_sim_exceptions.parquet",
    log:
        f"{LOGS}/evaluate/ground_truth_sim.log",
    benchmark:
        f"{BENCH}/evaluate/ground_truth_sim.tsv"
    params:
        config=stage_config("metrics", sim_subset=True),
        code=stage_digest("evaluate-gt-sim"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate-gt-sim --dataset {params.dataset:q} --rollouts {input.rollouts:q} "
        "--out {output.metrics:q} --exceptions {output.exceptions:q} --config {params.config:q} --log {log:q}"


rule evaluate_text_effect:
    input:
        full=f"{RESULTS}/metrics/{{variant}}/{{setting}}.parquet",
        ablation=f"{RESULTS}/metrics/{{ablation}}/{{setting}}.parquet",
    output:
        f"{RESULTS}/metrics/text_effect/{{variant}}_vs_{{ablation}}_{{setting}}.parquet",
    log:
        f"{LOGS}/evaluate/text_effect_{{variant}}_vs_{{ablation}}_{{setting}}.log",
    benchmark:
        f"{BENCH}/evaluate/text_effect_{{variant}}_vs_{{ablation}}_{{setting}}.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("evaluate-text-effect"),
    shell:
        "assemblybench evaluate-text-effect --full {input.full:q} --ablation {input.ablation:q} "
        "--out {output:q} --config {params.config:q} --log {log:q}"
