# The README's results section, regenerated from this run (not part of `all`:
# run `snakemake --cores 1 readme`).
#
# `assemblybench readme-results` replaces the lines between <!-- results:begin -->
# and <!-- results:end --> in README.md and copies the figures it links into docs/.
# README.md is written in place but not declared as an output: Snakemake would
# otherwise own a tracked file of the repository. The stamp holds the block written.

# named in the command, not in params (see VARIANTS_FILE in common.smk)
README_FILE = os.path.normpath(os.path.join(workflow.current_basedir, "..", "..", "README.md"))
README_DOCS = os.path.join(os.path.dirname(README_FILE), "docs")
# shown when the run has them; the validation table, the simulation diagnosis and the seeds and
# data-scaling studies are targets of their own
README_OPTIONAL = [f"{RESULTS}/tables/fit_generalisation.md", f"{RESULTS}/tables/validation.md",
                   f"{RESULTS}/tables/sim_diagnosis.md", f"{RESULTS}/figures/sim_diagnosis.png",
                   f"{RESULTS}/tables/seeds.md", f"{RESULTS}/figures/seeds.png",
                   f"{RESULTS}/tables/data_scaling.csv", f"{RESULTS}/figures/data_scaling.png"]


def readme_inputs(wildcards):
    """The report's tables and figures, and each optional file the default target builds or the run has."""
    optional = [p for p in README_OPTIONAL if p in final_outputs() or os.path.exists(p)]
    shown = [*REPORT_TABLE_FILES, *REPORT_FIGURE_FILES, f"{RESULTS}/figures/dataset_stats.png", *optional]
    return list(dict.fromkeys(shown))


rule readme_results:
    input:
        readme_inputs,
        assemblies=f"{DATASET}/assemblies.parquet",
    output:
        f"{RESULTS}/report/readme.stamp",
    log:
        f"{LOGS}/report/readme.log",
    benchmark:
        f"{BENCH}/report/readme.tsv"
    params:
        code=stage_digest("readme-results"),
        results=RESULTS,
        benchmarks=BENCH,
        name=NAME,
    shell:
        "assemblybench readme-results --results {params.results:q} --readme {README_FILE:q} --docs {README_DOCS:q} "
        "--name {params.name:q} --benchmarks {params.benchmarks:q} --stamp {output:q} --log {log:q}"


rule readme:
    input:
        rules.readme_results.output,
