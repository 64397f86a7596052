# One order model per distinct (model, modalities, masking) -- shared by the variants
# that agree on them -- and one trajectory model per row of config/variants.tsv.

from pathlib import Path
from snakemake.utils import Paramspace
import pandas as pd
from assemblybench.models.config import load_variant

VARIANTS_FILE = "config/variants.tsv"
variant_space = Paramspace(pd.read_csv(VARIANTS_FILE, sep="\t", dtype=str, keep_default_na=False))
VARIANT_NAMES = list(variant_space.dataframe["name"])
ORDER_OF_VARIANT = {n: load_variant(VARIANTS_FILE, n).order_key for n in VARIANT_NAMES}
# the first variant of each order model trains it (its columns define what the model sees)
VARIANT_OF_ORDER = {}
for _name, _key in ORDER_OF_VARIANT.items():
    VARIANT_OF_ORDER.setdefault(_key, _name)

wildcard_constraints:
    variant="|".join(VARIANT_NAMES),
    order_key="|".join(VARIANT_OF_ORDER),


rule train_order:
    input:
        features=f"results/{config['name']}/features/index.parquet",
        assemblies=f"results/{config['name']}/dataset/assemblies.parquet",
        variants=VARIANTS_FILE,
    output:
        model=f"results/{config['name']}/order/{{order_key}}/order.pt",
        curve=f"results/{config['name']}/order/{{order_key}}/order_curve.parquet",
    params:
        variant=lambda wildcards: VARIANT_OF_ORDER[wildcards.order_key],
        features=f"results/{config['name']}/features",
        dataset=f"results/{config['name']}/dataset",
        out=lambda wildcards, output: str(Path(output.model).parent),
        config=lambda wildcards: workflow.configfiles[-1],
    log:
        f"results/{config['name']}/logs/train_order/{{order_key}}.log",
    benchmark:
        f"results/{config['name']}/benchmarks/train_order/{{order_key}}.tsv"
    threads: 2
    shell:
        "assemblybench train --model order --variant {params.variant} --features {params.features} "
        "--dataset {params.dataset} --out {params.out} --config {params.config} --variants {input.variants} "
        "--threads {threads} --log {log} 2>> {log}"


rule train_variant:
    input:
        features=f"results/{config['name']}/features/index.parquet",
        assemblies=f"results/{config['name']}/dataset/assemblies.parquet",
        variants=VARIANTS_FILE,
    output:
        model=f"results/{config['name']}/variants/{{variant}}/trajectory.pt",
        curve=f"results/{config['name']}/variants/{{variant}}/trajectory_curve.parquet",
    params:
        features=f"results/{config['name']}/features",
        dataset=f"results/{config['name']}/dataset",
        out=lambda wildcards, output: str(Path(output.model).parent),
        config=lambda wildcards: workflow.configfiles[-1],
    log:
        f"results/{config['name']}/logs/train_variant/{{variant}}.log",
    benchmark:
        f"results/{config['name']}/benchmarks/train_variant/{{variant}}.tsv"
    threads: 2
    shell:
        "assemblybench train --model trajectory --variant {wildcards.variant} --features {params.features} "
        "--dataset {params.dataset} --out {params.out} --config {params.config} --variants {input.variants} "
        "--threads {threads} --log {log} 2>> {log}"
