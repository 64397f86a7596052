"""The paper's numbers, transcribed from its tables, and how our variants map onto its rows.

Units are the paper's: chamfer distances x 1e3, PA / SR / success rates in %.
Keys are our metric names (``metrics.evaluation``): ``kd``, ``scd``, ``pa``,
``sr``, ``acd_q25`` ... ``fcd_q75``, ``sim_pa``, ``sim_sr``, and for the
category and ablation tables ``macd``, ``mfcd`` (medians of ACD / FCD).
Settings are ``standard`` and ``gt_order``.

Every report table takes its row labels from ``VARIANT_LABELS``; renaming a
variant in ``config/variants.tsv`` only needs an edit here.
"""

from __future__ import annotations

# our variant name -> the paper's row label
VARIANT_LABELS = {
    "assemblydyno": "AssemblyDyno",
    "wo_text": "w/o text",
    "wo_trajectory": "w/o trajectory",
    "manualpa": "ManualPA",
    "wo_lp": "w/o L_P",
    "wo_lt": "w/o L_T",
    "wo_lr": "w/o L_R",
    "wo_lsr": "w/o L_SR",
    "lambda_r_1": "lambda_R = 1",
    "lambda_r_10": "lambda_R = 10",
    "lambda_sr_1": "lambda_SR = 1",
    "lambda_sr_10": "lambda_SR = 10",
    "lambda_sr_20": "lambda_SR = 20",
    "lambda_p_20": "lambda_P = 20",
    "assemblydyno_masked": "AssemblyDyno, masked",
    "manualpa_masked": "ManualPA, masked",
    # model-free sanity baselines (not in the paper): heuristic trajectory to a fixed guess
    "origin_identity": "Sanity: origin + identity",
    "mean_pose": "Sanity: mean pose",
}
SETTING_LABELS = {"standard": "Standard setting", "gt_order": "GT part order"}

# the variants of each table, in the paper's row order
MAIN_VARIANTS = ["assemblydyno", "wo_text", "wo_trajectory", "manualpa"]
OURS, BASELINE = "assemblydyno", "manualpa"
# rows added to every results table; a learned model should beat both on PA
SANITY_BASELINES = ["origin_identity", "mean_pose"]
ABLATION_VARIANTS = ["assemblydyno", "wo_lp", "wo_lt", "wo_lr", "wo_lsr"]
# lambda_sr_20 and lambda_p_20 are the paper's own weights: sensitivity rows where the main model
# takes others (config/variants_default.tsv); a table shows the rows its run's variants table has
SENSITIVITY_VARIANTS = ["lambda_r_1", "lambda_r_10", "lambda_sr_1", "lambda_sr_10", "lambda_sr_20", "lambda_p_20"]
TEXT_ABLATION = "wo_text"
# (model, masked variant or the unmasked one) rows of the masked-diagram table
MASKED_ROWS = [("assemblydyno", False), ("assemblydyno_masked", True), ("manualpa", False), ("manualpa_masked", True)]

_MAIN_COLUMNS = ["kd", "scd", "pa", "sr", "acd_q25", "acd_q50", "acd_q75", "fcd_q25", "fcd_q50", "fcd_q75", "sim_pa", "sim_sr"]


def _row(*values) -> dict:
    return {k: v for k, v in zip(_MAIN_COLUMNS, values) if v is not None}


# Table 2 (tab:main-metrics): part assembly results on the test split
MAIN = {
    ("standard", "assemblydyno"): _row(0.819, 3.91, 71.21, 34.64, 6.95, 34.77, 156.74, 3.31, 15.97, 110.30, 42.76, 13.57),
    ("standard", "wo_text"): _row(0.805, 3.83, 70.28, 35.00, 6.99, 33.68, 148.86, 3.03, 17.25, 99.77, 41.77, 15.00),
    ("standard", "wo_trajectory"): _row(0.819, 4.42, 67.63, 30.00, 104.73, 188.94, 317.76, 11.95, 58.52, 199.64, 22.09, 1.43),
    ("standard", "manualpa"): _row(0.788, 4.24, 70.04, 33.57, 104.66, 192.79, 325.50, 11.75, 56.04, 209.09, 23.24, 1.79),
    ("gt_order", "assemblydyno"): _row(None, 3.87, 79.69, 44.29, 3.23, 9.97, 29.74, 1.50, 4.43, 12.41, 70.15, 33.57),
    ("gt_order", "wo_text"): _row(None, 3.78, 78.19, 42.86, 3.45, 10.77, 35.28, 1.61, 4.85, 14.32, 67.96, 31.79),
    ("gt_order", "wo_trajectory"): _row(None, 3.80, 79.31, 43.21, 136.48, 235.16, 390.23, 6.90, 37.39, 197.65, 29.85, 3.57),
    ("gt_order", "manualpa"): _row(None, 4.15, 77.40, 39.28, 142.32, 230.52, 382.62, 6.02, 35.00, 196.51, 31.33, 2.14),
}

# Appendix table tab:category-sim-metrics: (setting, category) -> variant -> {macd, mfcd, sim_pa};
# category "all" is the whole test split
CATEGORY_ORDER = ["all", "stationary", "translational", "rotational", "insertion", "insert+rotate"]
CATEGORY_LABELS = {"all": "All", "stationary": "Stationary", "translational": "Translational", "rotational": "Rotational",
                   "insertion": "Insertion", "insert+rotate": "Insert + Rotate"}


def _cat(ours: tuple, base: tuple) -> dict:
    keys = ("macd", "mfcd", "sim_pa")
    return {"assemblydyno": dict(zip(keys, ours)), "manualpa": dict(zip(keys, base))}


CATEGORY = {
    ("standard", "all"): _cat((34.82, 15.97, 42.9), (192.79, 56.04, 23.2)),
    ("standard", "stationary"): _cat((5.92, 5.72, 61.1), (108.21, 4.41, 62.9)),
    ("standard", "translational"): _cat((33.73, 15.36, 43.8), (187.06, 50.92, 24.5)),
    ("standard", "rotational"): _cat((50.48, 26.76, 30.6), (272.77, 159.05, 5.6)),
    ("standard", "insertion"): _cat((147.83, 10.15, 48.8), (250.08, 40.26, 26.7)),
    ("standard", "insert+rotate"): _cat((206.59, 44.20, 14.3), (189.52, 82.64, 0.0)),
    ("gt_order", "all"): _cat((9.97, 4.43, 70.1), (230.52, 35.00, 31.3)),
    ("gt_order", "stationary"): _cat((2.78, 2.72, 77.5), (120.48, 2.53, 76.4)),
    ("gt_order", "translational"): _cat((9.43, 4.30, 70.9), (224.32, 30.25, 33.1)),
    ("gt_order", "rotational"): _cat((14.49, 7.21, 59.7), (373.30, 215.70, 6.5)),
    ("gt_order", "insertion"): _cat((100.24, 5.92, 73.3), (288.18, 40.24, 34.9)),
    ("gt_order", "insert+rotate"): _cat((117.38, 10.36, 42.9), (166.57, 67.83, 0.0)),
}

# Appendix table tab:ablation1 (GT part order): loss ablations and sensitivity
ABLATION_COLUMNS = ["scd", "pa", "sr", "macd", "mfcd", "sim_pa", "sim_sr"]
ABLATION = {
    name: dict(zip(ABLATION_COLUMNS, values))
    for name, values in {
        "assemblydyno": (3.87, 79.69, 44.29, 9.97, 4.43, 70.15, 33.57),
        "wo_lp": (4.09, 77.75, 38.57, 10.79, 5.11, 67.91, 27.50),
        "wo_lt": (4.19, 68.43, 27.86, 17.69, 6.92, 57.41, 25.00),
        "wo_lr": (3.97, 73.71, 37.14, 11.94, 5.26, 64.57, 26.43),
        "wo_lsr": (3.85, 79.17, 43.21, 16.98, 11.06, 47.18, 5.36),
        "lambda_r_1": (3.88, 78.64, 42.86, 10.15, 4.59, 69.11, 30.00),
        "lambda_r_10": (3.74, 79.49, 46.43, 9.16, 4.24, 70.20, 32.14),
        "lambda_sr_1": (3.71, 79.61, 44.64, 10.93, 5.65, 64.35, 20.00),
        "lambda_sr_10": (3.82, 79.20, 40.71, 10.04, 4.24, 70.04, 30.36),
    }.items()
}
ABLATION["lambda_sr_20"] = ABLATION["assemblydyno"]  # the paper's full model has lambda_SR = 20
ABLATION["lambda_p_20"] = ABLATION["assemblydyno"]  # ... and lambda_P = 20
ABLATION_SETTING = "gt_order"

# Appendix table tab:maskout (the unmasked ManualPA row equals its GT-order row of Table 2)
MASKED_SETTING = "gt_order"
MASKED = {
    "assemblydyno": {"scd": 3.81, "pa": 77.08, "sr": 40.36},
    "assemblydyno_masked": {"scd": 4.61, "pa": 69.20, "sr": 22.86},
    "manualpa": {"scd": 4.15, "pa": 77.40, "sr": 39.28},
    "manualpa_masked": {"scd": 6.02, "pa": 60.90, "sr": 9.286},
}

# Appendix table tab:sr-classic: success rate (%) of returning any plan within a time limit
CLASSICAL_TIME_LIMITS_S = [1, 2, 5, 10, 30, 60, 120]
CLASSICAL = {
    "RRT": dict(zip(CLASSICAL_TIME_LIMITS_S, (2.9, 3.6, 4.6, 5.0, 6.4, 6.8, 7.1))),
    "RRT-Connect": dict(zip(CLASSICAL_TIME_LIMITS_S, (2.9, 3.2, 3.6, 4.6, 5.4, 6.1, 7.1))),
    "Assemble Them All": dict(zip(CLASSICAL_TIME_LIMITS_S, (4.6, 8.6, 21.8, 34.6, 57.5, 72.1, 81.8))),
}
# spellings of the algorithm column (lower case, letters and digits only) -> the paper's label
ALGORITHM_ALIASES = {"rrt": "RRT", "rrtconnect": "RRT-Connect", "assemblethemall": "Assemble Them All", "ata": "Assemble Them All"}

# Appendix table tab:sim-settings: the simulator's most important parameters
SIM_SETTINGS = {
    "gravity": ("The gravity force.", 0.0),
    "substeps": ("Substeps between trajectory waypoints.", 60),
    "ka": ("The contact adhesion distance.", 0.0),
    "kd": ("The contact damping stiffness.", 1000.0),
    "ke": ("The contact elastic stiffness.", 100000.0),
    "kf": ("The contact friction stiffness.", 0.0),
    "mu": ("The coefficient of friction.", 0.0),
    "restitution": ("The coefficient of restitution.", 0.0),
    "thickness": ("The thickness of the shape.", 1e-05),
}

# Appendix "Physics-aware or physics-in-the-loop?": interpenetration post-processing of
# AssemblyDyno's final poses (GT part order), PA and SR in %
POSTPROCESS = {"pa_before": 79.69, "pa_after": 70.53, "sr_before": 44.29, "sr_after": 36.79}


def label(variant: str) -> str:
    """The paper's name of one of our variants (the variant name itself if it has none)."""
    return VARIANT_LABELS.get(variant, variant)
