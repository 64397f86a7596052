# The interactive 3D viewer: one page per assembly of report.viewer_split, under
# report/viewer/, with the true, predicted and simulated trajectories of
# report.viewer_variant beside the manual (src/assemblybench/report/viewer.py).
# A variant not in the variants table gives pages of the ground truth alone; one
# not simulated in the setting gives pages without the simulated track.

from assemblybench.config.digest import PACKAGE_DIR, files_digest

VIEWER_DIR = f"{RESULTS}/report/viewer"
VIEWER_VARIANT = config["report"]["viewer_variant"]
VIEWER_SETTING = config["report"]["viewer_setting"]
# the page's script, style and the vendored three.js are not Python: digested here
VIEWER_ASSETS = files_digest(
    sorted((PACKAGE_DIR / "report" / "viewer_assets").glob("*")) + sorted((PACKAGE_DIR / "report" / "vendor").glob("*.js"))
)


def viewer_inputs(wildcards=None):
    inputs = {"dataset": DATASET_TABLES, "manuals": MANUALS_TABLES}
    if VIEWER_VARIANT in VARIANT_NAMES:
        inputs["predictions"] = f"{RESULTS}/variants/{VIEWER_VARIANT}/predictions.parquet"
        inputs["metrics"] = f"{RESULTS}/metrics/{VIEWER_VARIANT}/{VIEWER_SETTING}.parquet"
        if is_simulated(VIEWER_VARIANT, VIEWER_SETTING):
            inputs["rollouts"] = f"{RESULTS}/variants/{VIEWER_VARIANT}/rollouts_{VIEWER_SETTING}.parquet"
    return inputs


def viewer_flags(input) -> list[str]:
    """--predictions/--rollouts/--metrics for the inputs the rule has, one word each (quoted by {params.flags:q})."""
    return [word for name in ("predictions", "rollouts", "metrics") if hasattr(input, name)
            for word in (f"--{name}", getattr(input, name))]


rule report_viewer:
    input:
        unpack(viewer_inputs),
    output:
        directory(VIEWER_DIR),
    log:
        f"{LOGS}/report/viewer.log",
    benchmark:
        f"{BENCH}/report/viewer.tsv"
    params:
        config=stage_config("report"),
        up_axis=config["manuals"]["up_axis"],  # the manual's camera turns about it
        code=stage_digest("viewer"),
        assets=VIEWER_ASSETS,
        flags=lambda wildcards, input: viewer_flags(input),
        dataset=DATASET,
        manuals=MANUALS,
    shell:
        "assemblybench viewer --dataset {params.dataset:q} --manuals {params.manuals:q} {params.flags:q} "
        "--up-axis {params.up_axis:q} --out {output:q} --config {params.config:q} --log {log:q}"
