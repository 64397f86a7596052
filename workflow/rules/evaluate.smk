# Metrics of every variant in both settings, the simulator's sanity check on the
# ground truth, and the text-effect data.


wildcard_constraints:
    setting="standard|gt_order",


rule evaluate_variant:
    input:
        dataset=DATASET_TABLES,
        predictions=f"{RESULTS}/predictions/{{variant}}/{{setting}}.parquet",
        rollouts=f"{RESULTS}/rollouts/{{variant}}/{{setting}}.parquet",
    output:
        metrics=f"{RESULTS}/metrics/{{variant}}/{{setting}}.parquet",
        failures=f"{RESULTS}/metrics/{{variant}}/{{setting}}_failures.parquet",
    log:
        f"{LOGS}/evaluate/{{variant}}_{{setting}}.log",
    benchmark:
        f"{BENCH}/evaluate/{{variant}}_{{setting}}.tsv"
    params:
        config=stage_config("metrics"),
        code=code_digest("metrics", "io", "stages/evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate --dataset {params.dataset} --predictions {input.predictions} "
        "--rollouts {input.rollouts} --variant {wildcards.variant} --setting {wildcards.setting} "
        "--out {output.metrics} --failures {output.failures} --config {params.config:q} --log {log}"


rule evaluate_gt_sim:
    input:
        dataset=DATASET_TABLES,
        rollouts=f"{RESULTS}/rollouts/ground_truth/gt_order.parquet",
    output:
        metrics=f"{RESULTS}/metrics/ground_truth_sim.parquet",
        exceptions=f"{RESULTS}/tables/ground_truth_sim_exceptions.parquet",
    log:
        f"{LOGS}/evaluate/ground_truth_sim.log",
    benchmark:
        f"{BENCH}/evaluate/ground_truth_sim.tsv"
    params:
        config=stage_config("metrics"),
        code=code_digest("metrics", "io", "stages/evaluate"),
        dataset=DATASET,
    shell:
        "assemblybench evaluate-gt-sim --dataset {params.dataset} --rollouts {input.rollouts} "
        "--out {output.metrics} --exceptions {output.exceptions} --config {params.config:q} --log {log}"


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
        code=code_digest("metrics", "stages/evaluate"),
    shell:
        "assemblybench evaluate-text-effect --full {input.full} --ablation {input.ablation} "
        "--out {output} --config {params.config:q} --log {log}"
