# Everything that is not a rule: config validation, paths, and small helpers.
import json

from snakemake.utils import validate

from assemblybench.config import code_digest

validate(config, schema="../schemas/config.schema.yaml", set_default=True)

NAME = config["name"]
RESULTS = f"results/{NAME}"
LOGS = f"logs/{NAME}"
BENCH = f"benchmarks/{NAME}"
DATASET = f"{RESULTS}/dataset"
DATASET_TABLES = [f"{DATASET}/{t}.parquet" for t in ("assemblies", "parts", "points", "trajectories", "steps", "rejects")]


def stage_config(*sections):
    """The seed and the named config sections, as the JSON a stage's --config takes."""
    return json.dumps({"seed": config["seed"], **{s: config.get(s, {}) for s in sections}}, sort_keys=True)


def final_outputs():
    """Every table and figure `snakemake --cores 2` should leave behind."""
    return [
        *DATASET_TABLES,
        f"{RESULTS}/tables/dataset_stats.md",
        f"{RESULTS}/figures/dataset_stats.png",
    ]
