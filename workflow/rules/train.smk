# One order model per distinct (model, modalities, masking), shared by the variants that
# agree on them, and one trajectory model per row of config/variants.tsv.

from snakemake.utils import Paramspace
import pandas as pd
from assemblybench.models.config import load_variant

VARIANTS_FILE = os.path.join(workflow.current_basedir, "..", "..", "config", "variants.tsv")
variant_space = Paramspace(pd.read_csv(VARIANTS_FILE, sep="\t", dtype=str, keep_default_na=False))
VARIANT_NAMES = list(variant_space.dataframe["name"])
ORDER_OF_VARIANT = {n: load_variant(VARIANTS_FILE, n).order_key for n in VARIANT_NAMES}
VARIANT_OF_ORDER = {}  # the first variant of an order model trains it (its columns say what it sees)
for _name, _key in ORDER_OF_VARIANT.items():
    VARIANT_OF_ORDER.setdefault(_key, _name)


wildcard_constraints:
    variant="|".join(VARIANT_NAMES),
    order_key="|".join(VARIANT_OF_ORDER),


rule train_order:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
        variants=VARIANTS_FILE,
    output:
        model=f"{RESULTS}/order/{{order_key}}/order.pt",
        curve=f"{RESULTS}/order/{{order_key}}/order_curve.parquet",
    log:
        f"{LOGS}/train_order/{{order_key}}.log",
    benchmark:
        f"{BENCH}/train_order/{{order_key}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=code_digest("models", "train"),
        variant=lambda wildcards: VARIANT_OF_ORDER[wildcards.order_key],
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    shell:
        "assemblybench train --model order --variant {params.variant} --features {params.features} "
        "--dataset {params.dataset} --out {params.out} --config {params.config:q} --variants {input.variants} "
        "--threads {threads} --log {log}"


rule train_variant:
    input:
        DATASET_TABLES,
        features=f"{RESULTS}/features/index.parquet",
        variants=VARIANTS_FILE,
    output:
        model=f"{RESULTS}/variants/{{variant}}/trajectory.pt",
        curve=f"{RESULTS}/variants/{{variant}}/trajectory_curve.parquet",
    log:
        f"{LOGS}/train_variant/{{variant}}.log",
    benchmark:
        f"{BENCH}/train_variant/{{variant}}.tsv"
    params:
        config=stage_config("features", "model", "train"),
        code=code_digest("models", "train"),
        features=f"{RESULTS}/features",
        dataset=DATASET,
        out=lambda wildcards, output: os.path.dirname(output.model),
    threads: 1
    shell:
        "assemblybench train --model trajectory --variant {wildcards.variant} --features {params.features} "
        "--dataset {params.dataset} --out {params.out} --config {params.config:q} --variants {input.variants} "
        "--threads {threads} --log {log}"
