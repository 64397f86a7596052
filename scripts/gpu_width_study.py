"""AssemblyDyno at several model widths and regularisations on one GPU (or the CPU), on a finished
default run's data (README: Configuration and scale-up, "Wider and longer-trained models on a
GPU"). Outside the workflow: the train stage's `fit`, the predict stage's poses and the evaluate
stage's metrics, on the validation split and the fit table's 60 training assemblies.

  pack RESULTS OUT.pt           here: the run's train / val samples (64 points a part, seed 0) in one file
  train OUT.pt DEADLINE_S DIR [DEVICE [NAMES]]
                                on the GPU host (DEVICE: cuda, or cpu for one thread a training;
                                NAMES: comma-separated keys of WIDTHS, DEFAULT_NAMES if none): one
                                training per name at once (seed 0, GT order, the epoch of lowest
                                validation loss kept, as in the workflow); at DEADLINE_S the ones
                                still running stop and their best epoch so far is kept; writes
                                DIR/predictions.parquet (both splits), DIR/curves.parquet, DIR/report.json;
                                the checkpoints stay in the temp folder's gpu_width_study/, where a rerun
                                resumes them
  evaluate DIR RESULTS          here: the project's evaluate stage on those predictions; DIR/summary.csv
  simulate DIR RESULTS NAME     here: Newton on the fit table's training assemblies, NAME's predicted
                                trajectories against the heuristic path to its final poses;
                                DIR/NAME/sim_summary.csv
  figure DIR OUT.png            the trainings' total loss by epoch, training and validation split

The host needs only torch, pandas, pyarrow, scipy, PyYAML, Pillow and trimesh (a wheel), with src/ on
PYTHONPATH; the packed samples of the 478 + 60 assemblies are 53 MB.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

# name: the model and train keys that differ from config/config.yaml (seed 0 every time), and the
# variants file its AssemblyDyno row (the loss weights) is read from: the first four calls trained the
# paper's weights (config/variants.tsv: lambda_P = lambda_SR = 20), not the default's (config.yaml's
# `variants`: 1 and 1). The widths of 256 and 768 train at lower learning rates: at 1e-3 they were
# unstable (docs/gpu_width_study.md)
PAPER_WIDTH = {"dim": 768, "heads": 8, "pointnet_channels": [64, 64, 64, 128, 1024]}
PAPER_WEIGHTS = {"variants": "config/variants.tsv"}
WIDTHS = {
    "d64_e100": {"epochs": 100, **PAPER_WEIGHTS},
    "d64_e400": {"epochs": 400, **PAPER_WEIGHTS},
    "d128_e300": {"dim": 128, "epochs": 300, **PAPER_WEIGHTS},
    "d256_e300": {"dim": 256, "heads": 8, "epochs": 300, **PAPER_WEIGHTS},
    "d768_e200": {**PAPER_WIDTH, "epochs": 200, **PAPER_WEIGHTS},
    "d768_e200_lr2e-4": {**PAPER_WIDTH, "epochs": 200, "lr": 2e-4, **PAPER_WEIGHTS},
    "d256_e150_lr3e-4": {"dim": 256, "heads": 8, "epochs": 150, "lr": 3e-4, **PAPER_WEIGHTS},
    "d768_e150_lr2e-4": {**PAPER_WIDTH, "epochs": 150, "lr": 2e-4, **PAPER_WEIGHTS},
    # batches of 32: a quarter of the steps an epoch, so four times the epochs in a call
    "d64_b32_e400": {"epochs": 400, "batch_size": 32, **PAPER_WEIGHTS},
    "d256_b32_e400_lr6e-4": {"dim": 256, "heads": 8, "epochs": 400, "batch_size": 32, "lr": 6e-4, **PAPER_WEIGHTS},
    "d768_b32_e400_lr4e-4": {**PAPER_WIDTH, "epochs": 400, "batch_size": 32, "lr": 4e-4, **PAPER_WEIGHTS},
    # regularised: does dropout or weight decay narrow the gap between fitting and generalising?
    "d256_b32_e300_lr6e-4": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32, "lr": 6e-4, **PAPER_WEIGHTS},
    "d256_b32_e300_lr6e-4_do0.3": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32, "lr": 6e-4, "dropout": 0.3,
                                   **PAPER_WEIGHTS},
    "d256_b32_e300_lr6e-4_wd0.05": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32, "lr": 6e-4,
                                    "weight_decay": 0.05, **PAPER_WEIGHTS},
    "d256_b32_e300_lr6e-4_do0.3_wd0.05": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32, "lr": 6e-4,
                                          "dropout": 0.3, "weight_decay": 0.05, **PAPER_WEIGHTS},
    # the default itself (its loss weights, width and epochs), and regularised the same way
    "default": {"epochs": 100},
    "default_do0.3": {"epochs": 100, "dropout": 0.3},
    "default_wd0.05": {"epochs": 100, "weight_decay": 0.05},
    # the third and fourth calls' settings again, with the default's loss weights
    "default_b32_e300": {"epochs": 300, "batch_size": 32},
    "default_d256_b32_e300_lr6e-4": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32, "lr": 6e-4},
    "default_d256_b32_e300_lr6e-4_do0.3_wd0.05": {"dim": 256, "heads": 8, "epochs": 300, "batch_size": 32,
                                                  "lr": 6e-4, "dropout": 0.3, "weight_decay": 0.05},
    "default_d768_b32_e300_lr4e-4": {**PAPER_WIDTH, "epochs": 300, "batch_size": 32, "lr": 4e-4},
}
REGULARISED = [n for n in WIDTHS if n.startswith("d256_b32_e300")]
DEFAULT_NAMES = ["d64_e100", "d256_e150_lr3e-4", "d768_e150_lr2e-4"]
MODEL_KEYS = {"dim", "heads", "pointnet_channels", "dropout"}
CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def configs(name: str, device: str):
    from assemblybench.models.config import ModelConfig, TrainConfig

    cfg = yaml.safe_load(CONFIG.read_text())
    changes = {k: v for k, v in WIDTHS[name].items() if k != "variants"}
    model = {**cfg["model"], **{k: v for k, v in changes.items() if k in MODEL_KEYS}}
    train = {**cfg["train"], **{k: v for k, v in changes.items() if k not in MODEL_KEYS}, "device": device}
    train.pop("distributed", None)  # how a training is spread, not what it trains
    return ModelConfig.from_dict(model), TrainConfig.from_dict(train, seed=0)


def variants_file(name: str) -> Path:
    """The variants table whose AssemblyDyno row config `name` trains: its own, else config.yaml's."""
    relative = WIDTHS[name].get("variants") or yaml.safe_load(CONFIG.read_text())["variants"]
    return CONFIG.parents[1] / relative


def pack(results: Path, out: Path) -> None:
    import torch

    from assemblybench.io.dataset import Dataset
    from assemblybench.models.data import load_samples

    cfg = yaml.safe_load(CONFIG.read_text())
    n_points, max_parts = cfg["train"]["n_points"], cfg["model"]["max_parts"]
    dataset, features = Dataset(results / "dataset"), results / "features"
    train = load_samples(dataset, features, "train", n_points, 0, False, max_parts)
    val = load_samples(dataset, features, "val", n_points, 0, False, max_parts)
    # the fit table's seeded subset; its samples are those of the whole split, so only their ids are stored
    fit_rows = load_samples(dataset, features, "train", n_points, 0, False, max_parts,
                            cfg["metrics"]["train_split_assemblies"])
    torch.save({"train": train, "val": val, "train_eval": [s.assembly_id for s in fit_rows]}, out)
    print(f"{out}: {len(train)} train, {len(val)} val, {len(fit_rows)} for the fit table")


def train_one(samples: Path, name: str, work: Path, device: str) -> None:
    import torch

    from assemblybench.models.config import load_variant
    from assemblybench.training.loop import fit

    torch.set_num_threads(1 if device == "cpu" else 2)  # on a CPU, one core a training, as in the workflow
    data = torch.load(samples, weights_only=False)
    model_cfg, train_cfg = configs(name, device)
    variant = load_variant(str(variants_file(name)), "assemblydyno")
    fit("trajectory", variant, model_cfg, train_cfg, data["train"], data["val"], work / name, device=torch.device(device))


def kept_model(folder: Path, device: str):
    """The finished training's model, or a stopped one's best epoch so far (its last checkpoint keeps it);
    with whether it finished and the last checkpoint (its curve and epoch)."""
    from assemblybench.models.checkpoint import build_model, load_checkpoint

    last = load_checkpoint(folder / "trajectory_last.pt", map_location=device)
    final = folder / "trajectory.pt"
    if final.exists():
        chosen = load_checkpoint(final, map_location=device)
        state, kept = chosen["model_state"], chosen["selected_epoch"]
    else:
        best = last.get("best") or {"model_state": last["model_state"], "epoch": last["epoch"]}
        state, kept = best["model_state"], best["epoch"]
    model = build_model(last["spec"]).to(device).eval()
    model.load_state_dict(state)
    return model, int(kept), final.exists(), last


def train(samples: Path, deadline_s: float, out: Path, device: str = "cuda", names: list[str] | None = None) -> None:
    import numpy as np
    import pandas as pd
    import torch

    from assemblybench.models.predict import predict_poses, prediction_rows

    work = Path(tempfile.gettempdir()) / "gpu_width_study"
    work.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    names = names or DEFAULT_NAMES
    start = time.time()
    procs = {name: subprocess.Popen([sys.executable, __file__, "train-one", str(samples), name, str(work), device],
                                    stdout=open(work / f"{name}.log", "w"), stderr=subprocess.STDOUT)
             for name in names}
    while time.time() - start < deadline_s and any(p.poll() is None for p in procs.values()):
        time.sleep(5)
    report: dict = {"train_wall_s": None}
    for name, p in procs.items():
        if p.poll() is None:
            p.kill()
        p.wait()
    report["train_wall_s"] = round(time.time() - start, 1)

    data = torch.load(samples, weights_only=False)
    by_id = {s.assembly_id: s for s in data["train"]}
    splits = {"val": data["val"], "train_eval": [by_id[a] for a in data["train_eval"]]}
    tables, curves = [], []
    for name in names:
        folder = work / name
        if not (folder / "trajectory_last.pt").exists():
            report[name] = {"trained": False}
            continue
        model, kept, finished, last = kept_model(folder, device)
        curves.append(pd.DataFrame(last["curve"]).assign(config=name))
        report[name] = {"trained": True, "finished": finished, "kept_epoch": kept, "last_epoch": int(last["epoch"]),
                        "params": sum(p.numel() for p in model.parameters())}
        for split, rows in splits.items():
            for s in rows:
                order = np.arange(s.n_parts)
                poses = predict_poses(model, s, order, s.trajectories.shape[1], device)
                tables.append(prediction_rows("assemblydyno", "gt_order", s, order, poses).assign(config=name, split=split))
    if not tables:
        raise SystemExit(f"no training finished an epoch within {deadline_s} s; see {work}/<name>.log")
    pd.concat(tables, ignore_index=True).astype({"step": "int32", "k": "int32"}).to_parquet(out / "predictions.parquet")
    pd.concat(curves, ignore_index=True).to_parquet(out / "curves.parquet")
    report["device"] = torch.cuda.get_device_name() if device == "cuda" else device
    (out / "report.json").write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))


def evaluate(folder: Path, results: Path) -> None:
    import pandas as pd

    from assemblybench.io import schema
    from assemblybench.report.generalisation import summarise

    cfg = yaml.safe_load(CONFIG.read_text())
    table = pd.read_parquet(folder / "predictions.parquet")
    rows = []
    for (name, split), t in table.groupby(["config", "split"], sort=False):
        d = folder / name
        d.mkdir(exist_ok=True)
        predictions, metrics_path = d / f"predictions_{split}.parquet", d / f"metrics_{split}.parquet"
        schema.write_table(t.drop(columns=["config", "split"]).reset_index(drop=True), predictions, schema.PREDICTIONS)
        # the validation target's and the fit table's metrics sections
        metrics = {**cfg["metrics"], "split": "val", "max_assemblies": 0} if split == "val" else \
            {**cfg["metrics"], "split": "train", "max_assemblies": cfg["metrics"]["train_split_assemblies"]}
        subprocess.run(["assemblybench", "evaluate", "--dataset", str(results / "dataset"), "--predictions",
                        str(predictions), "--variant", "assemblydyno", "--setting", "gt_order", "--out", str(metrics_path),
                        "--failures", str(d / f"failures_{split}.parquet"),
                        "--config", json.dumps({"seed": cfg["seed"], "metrics": metrics}, sort_keys=True),
                        "--log", str(d / f"evaluate_{split}.log")], check=True)
        rows.append({"config": name, "split": split, **summarise(schema.read_table(metrics_path, schema.METRICS))})
    summary = pd.DataFrame(rows)
    summary.to_csv(folder / "summary.csv", index=False)
    columns = ["config", "split", "pa", "pa_lo", "pa_hi", "sr", "scd", "final_error_q25", "final_error_q50",
               "final_error_q75"]
    print(summary[columns].to_string(float_format=lambda v: f"{v:.4f}"))


def heuristic_rows(predictions, samples):
    """GT-order prediction rows with the heuristic path (the w/o-trajectory rows' rule) to each part's
    final pose in `predictions` (rows of the samples' assemblies, part i at step i)."""
    import numpy as np
    import pandas as pd

    from assemblybench.io import schema
    from assemblybench.models.predict import heuristic_path, prediction_rows

    frames = []
    for s in samples:
        rows = predictions[predictions.assembly_id == s.assembly_id]
        T = int(rows.k.max()) + 1
        final = rows[rows.k == T - 1].set_index("part_id").loc[s.part_ids, schema.POSE_COLUMNS].to_numpy(float)
        order = np.arange(s.n_parts)
        frames.append(prediction_rows("assemblydyno", "gt_order", s, order, heuristic_path(final, s, order, T)))
    return pd.concat(frames, ignore_index=True).astype({"step": "int32", "k": "int32"})


def simulate(folder: Path, results: Path, name: str, workers: int = 2) -> None:
    """Newton on the fit table's 60 training assemblies, GT order: config `name`'s predicted trajectories
    and the heuristic path (the w/o-trajectory rows' rule) to the same predicted final poses, each run
    by the simulate stage and scored by the evaluate stage; DIR/<name>/sim_summary.csv."""
    import pandas as pd

    from assemblybench.io import schema
    from assemblybench.io.dataset import Dataset
    from assemblybench.models.data import load_samples
    from assemblybench.report.results import aggregate
    from assemblybench.report.seeds import paired_assemblies

    cfg = yaml.safe_load(CONFIG.read_text())
    seed, n_fit = cfg["seed"], cfg["metrics"]["train_split_assemblies"]
    table = pd.read_parquet(folder / "predictions.parquet")
    own = table[(table.config == name) & (table.split == "train_eval")].drop(columns=["config", "split"])
    if own.empty:
        raise SystemExit(f"{folder}/predictions.parquet: no training-split predictions of {name}")
    samples = load_samples(Dataset(results / "dataset"), results / "features", "train", cfg["train"]["n_points"], seed,
                           False, cfg["model"]["max_parts"], n_fit)
    if set(own.assembly_id) != {s.assembly_id for s in samples}:
        raise SystemExit(f"{folder}: the predictions are not of the fit table's {n_fit} training assemblies")
    out = folder / name
    out.mkdir(exist_ok=True)
    sources = {"predicted": own.reset_index(drop=True), "heuristic": heuristic_rows(own, samples)}
    sim = {**cfg["sim"], "split": "train", "max_assemblies": n_fit}
    metrics = {**cfg["metrics"], "split": "train", "max_assemblies": n_fit}
    runs, rows = [], []
    for source, predictions in sources.items():
        paths = {k: out / f"sim_{source}_{k}.parquet" for k in ("predictions", "rollouts", "metrics", "failures")}
        schema.write_table(predictions, paths["predictions"], schema.PREDICTIONS)
        subprocess.run(["assemblybench", "simulate", "--dataset", str(results / "dataset"), "--predictions",
                        str(paths["predictions"]), "--setting", "gt_order", "--out", str(paths["rollouts"]),
                        "--config", json.dumps({"seed": seed, "sim": sim}, sort_keys=True), "--workers", str(workers),
                        "--log", str(out / f"sim_{source}.log")], check=True)
        subprocess.run(["assemblybench", "evaluate", "--dataset", str(results / "dataset"), "--predictions",
                        str(paths["predictions"]), "--rollouts", str(paths["rollouts"]), "--variant", "assemblydyno",
                        "--setting", "gt_order", "--out", str(paths["metrics"]), "--failures", str(paths["failures"]),
                        "--config", json.dumps({"seed": seed, "metrics": metrics,
                                                "sim": {"split": "train", "max_assemblies": n_fit}}, sort_keys=True),
                        "--log", str(out / f"evaluate_sim_{source}.log")], check=True)
        m = schema.read_table(paths["metrics"], schema.METRICS)
        runs.append((0, source, m))
        values = aggregate(m)
        rows.append({"config": name, "trajectory": source, **{k: values[k] for k in ("pa", "sr", "sim_pa", "sim_sr")}})
    pair = paired_assemblies(runs, "predicted").iloc[0]
    summary = pd.DataFrame(rows).assign(only_predicted=int(pair["sim_sr_only_reference"]),
                                        only_heuristic=int(pair["sim_sr_only_model"]), sign_p=pair["sim_sr_sign_p"],
                                        sim_pa_diff=pair["sim_pa_diff"], sim_pa_diff_lo=pair["sim_pa_diff_lo"],
                                        sim_pa_diff_hi=pair["sim_pa_diff_hi"])
    summary.to_csv(out / "sim_summary.csv", index=False)
    print(summary.to_string(float_format=lambda v: f"{v:.4f}"))


def figure(folder: Path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd
    from matplotlib.lines import Line2D

    curves = pd.read_parquet(folder / "curves.parquet")
    device = json.loads((folder / "report.json").read_text()).get("device", "")
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for (name, g), color in zip(curves.groupby("config", sort=False), ("tab:gray", "tab:blue", "tab:red", "tab:green")):
        changes = WIDTHS[name]
        label = f"width {changes.get('dim', 64)}, batch {changes.get('batch_size', 8)}, lr {changes.get('lr', 1e-3):g}"
        label += "".join(f", {key} {changes[key]:g}" for key in ("dropout", "weight_decay") if key in changes)
        for component, style in (("val_total", "-"), ("total", "--")):
            c = g[g.component == component].sort_values("epoch")
            ax.plot(c.epoch + 1, c.value, color=color, ls=style, lw=1.5 if style == "-" else 1,
                    label=label if style == "-" else None)
    ax.set_yscale("log")
    ax.set_ylim(0.2, 3)
    ax.set_xlabel("epoch")
    ax.set_ylabel("total loss")
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="k"), Line2D([], [], color="k", ls="--", lw=1)]
    ax.legend(handles, labels + ["validation split", "training split"], fontsize=8, frameon=False)
    ax.set_title(f"AssemblyDyno, seed 0, {device}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv: list[str]) -> None:
    command, args = argv[0], argv[1:]
    if command == "pack":
        pack(Path(args[0]), Path(args[1]))
    elif command == "train":
        train(Path(args[0]), float(args[1]), Path(args[2]), *args[3:4], *([args[4].split(",")] if len(args) > 4 else []))
    elif command == "train-one":
        train_one(Path(args[0]), args[1], Path(args[2]), args[3])
    elif command == "evaluate":
        evaluate(Path(args[0]), Path(args[1]))
    elif command == "simulate":
        simulate(Path(args[0]), Path(args[1]), args[2])
    elif command == "figure":
        figure(Path(args[0]), Path(args[1]))
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    main(sys.argv[1:])
