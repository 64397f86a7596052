# Everything that is not a rule: config validation, paths, and small helpers.
import hashlib
import json
import os
import re

from snakemake.utils import validate

from assemblybench.config import check_splits, import_files, schema_path
from assemblybench.config.digest import stage_digest
from assemblybench.models.config import TRAJECTORY_ONLY_TRAIN_KEYS, load_variants

# the package's own schema (src/assemblybench/config/config.schema.yaml): the stages check against it too
validate(config, schema=schema_path(), set_default=True)
check_splits(config["dataset"]["splits"])  # before any assembly is planned

NAME = config["name"]
RESULTS = f"results/{NAME}"
LOGS = f"logs/{NAME}"
BENCH = f"benchmarks/{NAME}"
DATASET = f"{RESULTS}/dataset"
DATASET_TABLES = [f"{DATASET}/{t}.parquet" for t in ("assemblies", "parts", "points", "trajectories", "steps", "rejects")]


# One row per model variant (ablations, sensitivity, baselines): the table config["variants"] names
# (config/variants.tsv: the paper's; config/variants_default.tsv: the default's).
# Every row is checked here, when the workflow is parsed (a bad row is an error naming
# the row and the column), and names are restricted to [A-Za-z0-9_-]+: they become
# wildcards, file paths and command-line arguments.
VARIANTS_FILE = os.path.normpath(os.path.join(workflow.current_basedir, "..", "..", config["variants"]))
VARIANTS = load_variants(VARIANTS_FILE, mask_steps=config["features"]["mask_steps"])
# Commands name the file directly, and the jobs that read all of it (the report's) depend on its
# content, never on its path: params and inputs are part of a job's identity, and a path of the
# checkout there would rerun everything under a moved checkout.
with open(VARIANTS_FILE, "rb") as _table:
    VARIANTS_DIGEST = hashlib.sha256(_table.read()).hexdigest()[:16]
VARIANT_NAMES = list(VARIANTS)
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
    variant="|".join(map(re.escape, VARIANT_NAMES)),
    setting="standard|gt_order",


# Tables of the experiments outside the variant table, which the report reads
# (name -> path); a name left out is reported as "not run". Listed here, where
# every rule file sees them, so the order the rule files are included in does
# not matter.
FRICTION_TABLE = f"{RESULTS}/tables/friction.parquet"
POSTPROCESS_TABLE = f"{RESULTS}/tables/postprocess.parquet"
CLASSICAL_TABLE = f"{RESULTS}/classical/success.parquet"
# the classical planners start from the predictions of this row of the variants table;
# a table without it leaves the classical table out of the report ("not run")
CLASSICAL_VARIANT = "assemblydyno"
REPORT_EXTRA_INPUTS = {"friction": FRICTION_TABLE}
if CLASSICAL_VARIANT in VARIANT_NAMES:
    REPORT_EXTRA_INPUTS["classical"] = CLASSICAL_TABLE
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
# the keys that say how a job runs, not what it computes: a rule passes them as --workers
# {threads}, so another process count reruns nothing. The dataset cache and the manuals'
# fingerprint leave them out too; sim's are sim.tasks.RUN_ONLY_KEYS (not imported: it would
# bring Newton into parsing)
RUN_ONLY_KEYS = {"dataset": ("workers",), "manuals": ("workers",), "sim": ("workers",)}


def stage_config(*sections, only=None, sim_subset=False, sim=None):
    """The seed and the named config sections, as the JSON a stage's --config takes.

    only: {section: keys}, sections of which the stage gets only those keys, so a change to
    any other key of them leaves its jobs as they are.
    sim_subset: also the sim keys of SIM_SUBSET_KEYS, for a stage that must know which
    assemblies were simulated; only those keys, so a simulator setting reaches it
    through its rollouts alone.
    sim: the sim section to use instead of the config's (a study that simulates another subset).
    """
    sections_of = {**config, "sim": config.get("sim", {}) if sim is None else sim}
    only = {**(only or {}), **({"sim": SIM_SUBSET_KEYS} if sim_subset else {})}
    out = {"seed": config["seed"], **{s: sections_of.get(s, {}) for s in sections}}
    for section, keys in only.items():
        out[section] = {k: v for k, v in sections_of.get(section, {}).items() if k in keys}
    for section, keys in RUN_ONLY_KEYS.items():
        if section in out:
            out[section] = {k: v for k, v in out[section].items() if k not in keys}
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
