# Result tables (Markdown, CSV, LaTeX), figures (PNG, PDF) and the HTML report.
# The inputs of experiments outside the variant table are REPORT_EXTRA_INPUTS
# (rules/common.smk).


# the light list of names, not report.build (matplotlib, trimesh)
from assemblybench.report.names import FIGURES as REPORT_FIGURES
from assemblybench.report.names import TABLES as REPORT_TABLES

REPORT_VARIANTS = VARIANT_NAMES
REPORT_SETTINGS = SETTINGS
REPORT_QUALITATIVE = config.get("report", {}).get("qualitative_variant", "assemblydyno")
REPORT_TEXT_PAIR = ("assemblydyno", "wo_text")
REPORT_TABLE_FILES = [f"{RESULTS}/tables/{t}.{ext}" for t in REPORT_TABLES for ext in ("md", "csv", "tex")]
REPORT_FIGURE_FILES = [f"{RESULTS}/figures/{f}.{ext}" for f in REPORT_FIGURES for ext in ("png", "pdf")]


def report_metrics_inputs(wildcards=None):
    """METRICS of every variant in both settings, the simulator check and the text-effect tables."""
    inputs = {
        "metrics": [f"{RESULTS}/metrics/{v}/{s}.parquet" for v in REPORT_VARIANTS for s in REPORT_SETTINGS],
        "gt_sim": f"{RESULTS}/metrics/ground_truth_sim.parquet",
        "gt_sim_exceptions": f"{RESULTS}/tables/ground_truth_sim_exceptions.parquet",
    }
    if all(v in REPORT_VARIANTS for v in REPORT_TEXT_PAIR):
        full, ablation = REPORT_TEXT_PAIR
        inputs["text_effect"] = [f"{RESULTS}/metrics/text_effect/{full}_vs_{ablation}_{s}.parquet" for s in REPORT_SETTINGS]
    return inputs


def report_figure_inputs(wildcards=None):
    inputs = report_metrics_inputs()
    inputs["training_curves"] = [f"{RESULTS}/variants/{v}/trajectory_curve.parquet" for v in REPORT_VARIANTS
                                 if v in LEARNED_VARIANTS] + [
        f"{RESULTS}/order/{key}/order_curve.parquet" for key in VARIANT_OF_ORDER
    ]
    inputs["dataset"] = DATASET_TABLES
    inputs["manual_steps"] = f"{RESULTS}/manuals/steps.parquet"
    if REPORT_QUALITATIVE in REPORT_VARIANTS:
        inputs["predictions"] = f"{RESULTS}/variants/{REPORT_QUALITATIVE}/predictions.parquet"
        setting = config.get("report", {}).get("qualitative_setting", "gt_order")
        if is_simulated(REPORT_QUALITATIVE, setting):
            inputs["rollouts"] = f"{RESULTS}/variants/{REPORT_QUALITATIVE}/rollouts_{setting}.parquet"
    return inputs


def report_flags(input) -> list[str]:
    """Command-line flags for the inputs a rule has (absent ones are reported as not run), as a
    list of words that the shell command quotes one by one (`{params.flags:q}`)."""
    flags = []
    for name in ("gt_sim", "gt_sim_exceptions", "friction", "postprocess", "classical", "predictions", "rollouts"):
        if hasattr(input, name):
            flags += [f"--{name.replace('_', '-')}", getattr(input, name)]
    for name in ("text_effect", "training_curves"):
        if hasattr(input, name):
            flags += [f"--{name.replace('_', '-')}", *getattr(input, name)]
    return flags


rule report_tables:
    input:
        unpack(lambda wildcards: {**report_metrics_inputs(), **REPORT_EXTRA_INPUTS}),
    output:
        REPORT_TABLE_FILES,
    log:
        f"{LOGS}/report/tables.log",
    benchmark:
        f"{BENCH}/report/tables.tsv"
    params:
        config=stage_config("report", "metrics", "sim"),
        code=stage_digest("report"),
        flags=lambda wildcards, input: report_flags(input),
        results=RESULTS,
        variants=VARIANTS_DIGEST,
    shell:
        "assemblybench report --results {params.results:q} --only tables --variants {VARIANTS_FILE:q} {params.flags:q} "
        "--config {params.config:q} --log {log:q}"


rule report_figures:
    input:
        unpack(lambda wildcards: {**report_figure_inputs(), **REPORT_EXTRA_INPUTS}),
    output:
        REPORT_FIGURE_FILES,
    log:
        f"{LOGS}/report/figures.log",
    benchmark:
        f"{BENCH}/report/figures.tsv"
    params:
        config=stage_config("report", "metrics", "sim"),
        code=stage_digest("report"),
        flags=lambda wildcards, input: report_flags(input),
        results=RESULTS,
        variants=VARIANTS_DIGEST,
    shell:
        "assemblybench report --results {params.results:q} --only figures --variants {VARIANTS_FILE:q} {params.flags:q} "
        "--config {params.config:q} --log {log:q}"


rule report_page:
    input:
        REPORT_TABLE_FILES,
        REPORT_FIGURE_FILES,
        dataset_stats=[f"{RESULTS}/tables/dataset_stats.csv", f"{RESULTS}/figures/dataset_stats.png"],
        manual_steps=f"{RESULTS}/manuals/steps.parquet",
        viewer=VIEWER_DIR,  # rules/viewer.smk; the page links every viewer page
    output:
        f"{RESULTS}/report/index.html",
    log:
        f"{LOGS}/report/page.log",
    benchmark:
        f"{BENCH}/report/page.tsv"
    params:
        config=stage_config("report", "metrics", "sim"),
        code=stage_digest("report"),
        results=RESULTS,
        variants=VARIANTS_DIGEST,
    shell:
        "assemblybench report --results {params.results:q} --only page --variants {VARIANTS_FILE:q} --page {output:q} "
        "--viewer {input.viewer:q} --config {params.config:q} --log {log:q}"
