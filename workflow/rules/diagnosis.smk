# Why simulated success lags static success, on the validation split (target `diagnosis`, not
# in the default run): the GT-order predictions of diagnosis.variants, and every final pose the
# true one with the first variant's approach or the heuristic's (oracle-final-poses), each
# simulated with its starts as predicted and backed out (back-out-starts) on all validation
# assemblies, evaluated, and tabulated (sim-diagnosis-table). Beside them the precision curve:
# the true final poses displaced by each of diagnosis.offsets with the first variant's approach
# or the heuristic's path, starts as predicted. It reuses the `validation` target's predictions;
# no training. About 70 minutes on 2 cores.

DIAGNOSIS = config["diagnosis"]
DIAGNOSIS_REFERENCE = DIAGNOSIS["variants"][0]
DIAGNOSIS_SOURCES = [*DIAGNOSIS["variants"], "oracle_predicted", "oracle_heuristic"]  # each with both starts
DIAGNOSIS_OFFSETS = [f"{r:g}" for r in DIAGNOSIS["offsets"]]  # as in the source names (sim_diagnosis.offset_source)
DIAGNOSIS_DISPLACED = ("oracle_offset", "oracle_heuristic_offset")  # the first variant's approach, the heuristic's
DIAGNOSIS_OFFSET_SOURCES = [f"{d}_{r}" for d in DIAGNOSIS_DISPLACED for r in DIAGNOSIS_OFFSETS]  # starts as predicted only
DIAGNOSIS_CASES = [f"{s}/{starts}" for s in DIAGNOSIS_SOURCES for starts in ("as_predicted", "backed_out")]
DIAGNOSIS_CASES += [f"{s}/as_predicted" for s in DIAGNOSIS_OFFSET_SOURCES]
# all validation assemblies simulated and scored
DIAGNOSIS_SIM = {**config["sim"], "split": "val", "max_assemblies": 0}
DIAGNOSIS_DIR = f"{RESULTS}/diagnosis"


wildcard_constraints:
    source="|".join(map(re.escape, DIAGNOSIS_SOURCES + DIAGNOSIS_OFFSET_SOURCES)),
    starts="as_predicted|backed_out",
    approach="predicted|heuristic",
    offset="|".join(map(re.escape, DIAGNOSIS_OFFSETS)) or "(?!)",
    displaced="|".join(DIAGNOSIS_DISPLACED),


def diagnosis_problem():
    """What is wrong with the diagnosis section for this variants table, or None (checked when
    the target is planned, like the seeds section)."""
    unknown = [v for v in DIAGNOSIS["variants"] if v not in VARIANTS or not VARIANTS[v].learned]
    if unknown:  # the schema asks for at least one
        return f"config diagnosis.variants: {unknown} are not learned variants of {VARIANTS_FILE}"
    return None


def case_predictions(source, starts):
    """What one case commands: the source's predictions, or those with their starts backed out."""
    if starts == "as_predicted" and source in DIAGNOSIS["variants"]:
        return f"{RESULTS}/variants/{source}/predictions_val.parquet"
    return f"{DIAGNOSIS_DIR}/{source}/{starts}/predictions.parquet"


def diagnosis_case_predictions(wildcards):
    return case_predictions(wildcards.source, wildcards.starts)


def diagnosis_evaluate_config():
    """The metrics section on the whole validation split, and the sim keys that say which
    assemblies were simulated (all of the split)."""
    metrics = {**config["metrics"], "split": "val", "max_assemblies": 0}
    sim = {k: DIAGNOSIS_SIM[k] for k in SIM_SUBSET_KEYS}
    return json.dumps({"seed": config["seed"], "metrics": metrics, "sim": sim}, sort_keys=True)


def diagnosis_variant(wildcards):
    """The variant name the predictions' rows carry (the oracles keep the reference's)."""
    return wildcards.source if wildcards.source in DIAGNOSIS["variants"] else DIAGNOSIS_REFERENCE


rule diagnosis_oracle:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{DIAGNOSIS_REFERENCE}/predictions_val.parquet",
    output:
        f"{DIAGNOSIS_DIR}/oracle_{{approach}}/as_predicted/predictions.parquet",
    log:
        f"{LOGS}/diagnosis/oracle_{{approach}}.log",
    benchmark:
        f"{BENCH}/diagnosis/oracle_{{approach}}.tsv"
    params:
        code=stage_digest("oracle-final-poses"),
        dataset=DATASET,
    shell:
        "assemblybench oracle-final-poses --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--approach {wildcards.approach:q} --out {output:q} --log {log:q}"


rule diagnosis_oracle_offset:
    input:
        DATASET_TABLES,
        predictions=f"{RESULTS}/variants/{DIAGNOSIS_REFERENCE}/predictions_val.parquet",
    output:
        f"{DIAGNOSIS_DIR}/{{displaced}}_{{offset}}/as_predicted/predictions.parquet",
    log:
        f"{LOGS}/diagnosis/{{displaced}}_{{offset}}.log",
    benchmark:
        f"{BENCH}/diagnosis/{{displaced}}_{{offset}}.tsv"
    params:
        code=stage_digest("oracle-final-poses"),
        dataset=DATASET,
        seed=config["seed"],
        approach=lambda wildcards: "heuristic" if wildcards.displaced == "oracle_heuristic_offset" else "predicted",
    shell:
        "assemblybench oracle-final-poses --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--approach {params.approach:q} --offset {wildcards.offset:q} --seed {params.seed:q} --out {output:q} --log {log:q}"


rule diagnosis_back_out:
    input:
        DATASET_TABLES,
        predictions=lambda wildcards: case_predictions(wildcards.source, "as_predicted"),
    output:
        predictions=f"{DIAGNOSIS_DIR}/{{source}}/backed_out/predictions.parquet",
        moves=f"{DIAGNOSIS_DIR}/{{source}}/backed_out/moves.csv",
    log:
        f"{LOGS}/diagnosis/{{source}}_back_out.log",
    benchmark:
        f"{BENCH}/diagnosis/{{source}}_back_out.tsv"
    params:
        code=stage_digest("back-out-starts"),
        dataset=DATASET,
    shell:
        "assemblybench back-out-starts --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--setting gt_order --out {output.predictions:q} --moves {output.moves:q} --log {log:q}"


rule diagnosis_simulate:
    input:
        DATASET_TABLES,
        predictions=diagnosis_case_predictions,
    output:
        f"{DIAGNOSIS_DIR}/{{source}}/{{starts}}/rollouts.parquet",
    log:
        f"{LOGS}/diagnosis/{{source}}_{{starts}}_simulate.log",
    benchmark:
        f"{BENCH}/diagnosis/{{source}}_{{starts}}_simulate.tsv"
    params:
        config=stage_config("sim", sim=DIAGNOSIS_SIM),
        code=stage_digest("simulate"),
        dataset=DATASET,
    threads: config["sim"]["workers"]
    shell:
        "assemblybench simulate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--setting gt_order --out {output:q} --config {params.config:q} --workers {threads} --log {log:q}"


rule diagnosis_evaluate:
    input:
        DATASET_TABLES,
        predictions=diagnosis_case_predictions,
        rollouts=f"{DIAGNOSIS_DIR}/{{source}}/{{starts}}/rollouts.parquet",
    output:
        metrics=f"{DIAGNOSIS_DIR}/{{source}}/{{starts}}/metrics.parquet",
        failures=f"{DIAGNOSIS_DIR}/{{source}}/{{starts}}/failures.parquet",
    log:
        f"{LOGS}/diagnosis/{{source}}_{{starts}}_evaluate.log",
    benchmark:
        f"{BENCH}/diagnosis/{{source}}_{{starts}}_evaluate.tsv"
    params:
        config=diagnosis_evaluate_config(),
        code=stage_digest("evaluate"),
        dataset=DATASET,
        variant=diagnosis_variant,
    shell:
        "assemblybench evaluate --dataset {params.dataset:q} --predictions {input.predictions:q} "
        "--rollouts {input.rollouts:q} --variant {params.variant:q} --setting gt_order "
        "--out {output.metrics:q} --failures {output.failures:q} --config {params.config:q} --log {log:q}"


def diagnosis_table_inputs(wildcards):
    """Every case's metrics, rollouts and commanded predictions, and each back-out's moves."""
    problem = diagnosis_problem()
    if problem:
        raise ValueError(problem)
    return {"metrics": [f"{DIAGNOSIS_DIR}/{case}/metrics.parquet" for case in DIAGNOSIS_CASES],
            "rollouts": [f"{DIAGNOSIS_DIR}/{case}/rollouts.parquet" for case in DIAGNOSIS_CASES],
            "predictions": [case_predictions(*case.split("/")) for case in DIAGNOSIS_CASES],
            "moves": [f"{DIAGNOSIS_DIR}/{s}/backed_out/moves.csv" for s in DIAGNOSIS_SOURCES]}


def diagnosis_flags(kind):
    """CASE=PATH items of one kind of file for sim-diagnosis-table."""
    if kind == "moves":
        return lambda wildcards, input: [f"{s}/backed_out={p}" for s, p in zip(DIAGNOSIS_SOURCES, input.moves)]
    return lambda wildcards, input: [f"{case}={p}" for case, p in zip(DIAGNOSIS_CASES, getattr(input, kind))]


rule diagnosis_table:
    input:
        DATASET_TABLES,
        unpack(diagnosis_table_inputs),
    output:
        md=f"{RESULTS}/tables/sim_diagnosis.md",
        csv=f"{RESULTS}/tables/sim_diagnosis.csv",
        paired=f"{RESULTS}/tables/sim_diagnosis_paired.csv",
        figure=f"{RESULTS}/figures/sim_diagnosis.png",
        precision_figure=f"{RESULTS}/figures/sim_precision.png",
    log:
        f"{LOGS}/report/sim_diagnosis_table.log",
    benchmark:
        f"{BENCH}/report/sim_diagnosis_table.tsv"
    params:
        config=stage_config("metrics"),
        code=stage_digest("sim-diagnosis-table"),
        dataset=DATASET,
        metrics=diagnosis_flags("metrics"),
        rollouts=diagnosis_flags("rollouts"),
        predictions=diagnosis_flags("predictions"),
        moves=diagnosis_flags("moves"),
        figure=lambda wildcards, output: os.path.splitext(output.figure)[0],
        precision_figure=lambda wildcards, output: os.path.splitext(output.precision_figure)[0],
    shell:
        "assemblybench sim-diagnosis-table --dataset {params.dataset:q} --metrics {params.metrics:q} "
        "--rollouts {params.rollouts:q} --predictions {params.predictions:q} --moves {params.moves:q} "
        "--reference {DIAGNOSIS_REFERENCE:q} --out-md {output.md:q} --out-csv {output.csv:q} --out-paired-csv {output.paired:q} "
        "--figure {params.figure:q} --precision-figure {params.precision_figure:q} --config {params.config:q} --log {log:q}"


rule diagnosis:
    input:
        rules.diagnosis_table.output,
