# Test-split predictions of one variant, standard and GT-order settings.

rule predict_variant:
    input:
        order=lambda wildcards: f"results/{config['name']}/order/{ORDER_OF_VARIANT[wildcards.variant]}/order.pt",
        trajectory=f"results/{config['name']}/variants/{{variant}}/trajectory.pt",
        features=f"results/{config['name']}/features/index.parquet",
        assemblies=f"results/{config['name']}/dataset/assemblies.parquet",
        variants=VARIANTS_FILE,
    output:
        f"results/{config['name']}/variants/{{variant}}/predictions.parquet",
    params:
        features=f"results/{config['name']}/features",
        dataset=f"results/{config['name']}/dataset",
        config=lambda wildcards: workflow.configfiles[-1],
    log:
        f"results/{config['name']}/logs/predict_variant/{{variant}}.log",
    benchmark:
        f"results/{config['name']}/benchmarks/predict_variant/{{variant}}.tsv"
    threads: 2
    shell:
        "assemblybench predict --variant {wildcards.variant} --order-model {input.order} "
        "--trajectory-model {input.trajectory} --features {params.features} --dataset {params.dataset} "
        "--variants {input.variants} --config {params.config} --out {output} --threads {threads} --log {log} 2>> {log}"
