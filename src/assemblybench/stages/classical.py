"""`assemblybench classical`: RRT and RRT-Connect from predicted final poses vs our planner.

Reads the dataset folder and one variant's PREDICTIONS table, plans the steps
of ``classical.setting`` chosen by ``classical.split`` / ``classical.max_steps``
(see ``baselines.classical``) and writes two tables: CLASSICAL_SUCCESS (the
appendix table: algorithm, time_limit_s, success_rate, n) and CLASSICAL_STEPS
(one row per step and planner, with the reason a step failed).
"""

from __future__ import annotations

import logging
import time

import pandas as pd
from tqdm import tqdm

from ..baselines.classical import ClassicalConfig, evaluate_classical
from ..config import load_config
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("classical", help="RRT / RRT-Connect from predicted final poses (appendix table)")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="one variant's predictions table (PREDICTIONS schema)")
    p.add_argument("--out", required=True, help="success table to write (CLASSICAL_SUCCESS schema)")
    p.add_argument("--steps-out", required=True, help="per-step table to write (CLASSICAL_STEPS schema)")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run_classical)


def run_classical(args) -> int:
    log_to(args.log)
    config = load_config(args.config)
    cfg = ClassicalConfig.from_dict(config.get("classical"), seed=int(config.get("seed", 0)))
    dataset = Dataset(args.dataset)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    log.info("classical planning: planners %s, limits %s s, setting %s, split %s, at most %s steps (worst case %.0f s)",
             list(cfg.planners), list(cfg.time_limits_s), cfg.setting, cfg.split, cfg.max_steps,
             (cfg.max_steps or float("nan")) * cfg.max_time_s * len(cfg.planners))
    start = time.perf_counter()
    success, steps = evaluate_classical(dataset, predictions, cfg, progress=lambda total: tqdm(total=total, desc="classical", unit="step"))
    schema.write_table(steps, args.steps_out, schema.CLASSICAL_STEPS)
    schema.write_table(success, args.out, schema.CLASSICAL_SUCCESS)
    for planner, mine in steps.groupby("algorithm", sort=False):
        log.info("%s: %d steps, %d solved, %d goals in collision (%d true goals in collision), statuses %s", planner,
                 len(mine), int(mine.solved.sum()), int(mine.goal_in_collision.fillna(False).astype(bool).sum()),
                 int(mine.true_goal_in_collision.fillna(False).astype(bool).sum()), mine.status.value_counts().to_dict())
    with pd.option_context("display.width", 160):
        log.info("success rates:\n%s", success.to_string(index=False))
    log.info("classical planning took %.1f s", time.perf_counter() - start)
    return 0
