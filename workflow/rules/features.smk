# Frozen per-step features (difference-image patch tokens, text embeddings), cached once.

rule features_encode:
    input:
        assemblies=f"results/{config['name']}/dataset/assemblies.parquet",
        steps=f"results/{config['name']}/manuals/steps.parquet",
    output:
        index=f"results/{config['name']}/features/index.parquet",
    params:
        dataset=f"results/{config['name']}/dataset",
        manuals=f"results/{config['name']}/manuals",
        out=f"results/{config['name']}/features",
        config=lambda wildcards: workflow.configfiles[-1],
    log:
        f"results/{config['name']}/logs/features.log",
    benchmark:
        f"results/{config['name']}/benchmarks/features.tsv"
    threads: 2
    shell:
        "assemblybench features --dataset {params.dataset} --manuals {params.manuals} --out {params.out} "
        "--config {params.config} --threads {threads} --log {log} 2>> {log}"
