# Everything that is not a rule: config validation, paths, and small helpers.
import json
import os

import pandas as pd
from snakemake.utils import Paramspace, validate

from assemblybench.config import schema_path
from assemblybench.config.digest import stage_digest
from assemblybench.models.config import load_variant

# the package's own schema (src/assemblybench/config/config.schema.yaml): the stages check against it too
validate(config, schema=schema_path(), set_default=True)

NAME = config["name"]
RESULTS = f"results/{NAME}"
LOGS = f"logs/{NAME}"
BENCH = f"benchmarks/{NAME}"
DATASET = f"{RESULTS}/dataset"
DATASET_TABLES = [f"{DATASET}/{t}.parquet" for t in ("assemblies", "parts", "points", "trajectories", "steps", "rejects")]


# One row per model variant (ablations, sensitivity, baselines): config/variants.tsv.
VARIANTS_FILE = os.path.normpath(os.path.join(workflow.current_basedir, "..", "..", config["variants"]))
variant_space = Paramspace(pd.read_csv(VARIANTS_FILE, sep="\t", dtype=str, keep_default_na=False))
VARIANT_NAMES = list(variant_space.dataframe["name"])
VARIANTS = {name: load_variant(VARIANTS_FILE, name) for name in VARIANT_NAMES}
SETTINGS = ["standard", "gt_order"]
# variants that agree on everything the order model sees share one order model,
# trained by the first of them; the sanity baselines (model origin_identity, mean_pose)
# train nothing
LEARNED_VARIANTS = [name for name, v in VARIANTS.items() if v.learned]
ORDER_OF_VARIANT = {name: VARIANTS[name].order_key for name in LEARNED_VARIANTS}
VARIANT_OF_ORDER = {}
for _name, _key in ORDER_OF_VARIANT.items():
    VARIANT_OF_ORDER.setdefault(_key, _name)


wildcard_constraints:
    variant="|".join(VARIANT_NAMES),
    setting="standard|gt_order",


# Tables of the experiments outside the variant table, which the report reads
# (name -> path); a name left out is reported as "not run". Listed here, where
# every rule file sees them, so the order the rule files are included in does
# not matter.
FRICTION_TABLE = f"{RESULTS}/tables/friction.parquet"
POSTPROCESS_TABLE = f"{RESULTS}/tables/postprocess.parquet"
CLASSICAL_TABLE = f"{RESULTS}/classical/success.parquet"
REPORT_EXTRA_INPUTS = {"friction": FRICTION_TABLE, "classical": CLASSICAL_TABLE}
if config["sim_experiments"]["postprocess_variant"] in VARIANT_NAMES:
    REPORT_EXTRA_INPUTS["postprocess"] = POSTPROCESS_TABLE


def variant_row(name, *, training_only=True):
    """A variant's row as JSON: a rule's param, so editing one row reruns only its jobs."""
    row = VARIANTS[name].to_dict()
    if training_only:  # what the models see; the description and the simulated settings do not change them
        row.pop("description")
        row.pop("simulate")
    return json.dumps(row, sort_keys=True)


def order_row(order_key):
    """The fields that define an order model (shared by several variants)."""
    row = json.loads(variant_row(VARIANT_OF_ORDER[order_key]))
    return json.dumps({k: row[k] for k in ("model", "use_text", "use_image", "mask_steps")}, sort_keys=True)


def is_simulated(variant, setting):
    return setting in VARIANTS[variant].simulated_settings


# the sim keys that choose the simulated assemblies (sim.config.simulated_ids)
SIM_SUBSET_KEYS = ("split", "max_assemblies")


def stage_config(*sections, sim_subset=False):
    """The seed and the named config sections, as the JSON a stage's --config takes.

    sim_subset: also the sim keys of SIM_SUBSET_KEYS, for a stage that must know which
    assemblies were simulated; only those keys, so a simulator setting reaches it
    through its rollouts alone.
    """
    out = {"seed": config["seed"], **{s: config.get(s, {}) for s in sections}}
    if sim_subset:
        out["sim"] = {k: v for k, v in config.get("sim", {}).items() if k in SIM_SUBSET_KEYS}
    return json.dumps(out, sort_keys=True)


def final_outputs():
    """Every table and figure `snakemake --cores 2` should leave behind."""
    return [
        *DATASET_TABLES,
        f"{RESULTS}/tables/dataset_stats.md",
        f"{RESULTS}/figures/dataset_stats.png",
        f"{RESULTS}/manuals/steps.parquet",
        *REPORT_TABLE_FILES,
        *REPORT_FIGURE_FILES,
        f"{RESULTS}/report/index.html",
        f"{RESULTS}/tables/fit_generalisation.md",
    ]
