"""Cache of frozen per-step features: image patch tokens and text embeddings.

One ``<features>/tokens/<assembly_id>.pt`` per assembly holding, in step order:

* ``image``         (N, K, C) float16  tokens of the difference images
* ``image_masked``  (N, K, C) float16  the same with 1..`mask_steps` diagrams
  hidden (zeros there; the next visible step differenced against the last
  visible diagram), for the multiple-parts-per-step study
* ``visible``, ``visible_masked`` (N,) bool; ``text`` (N, E) float32 unit vectors;
  ``has_text`` (N,) bool; ``part_ids`` list[str]
* ``manual_camera`` str and ``manual_frame`` list of 4 floats: the manual's camera and
  the quaternion of the world -> manual-frame turn (``manuals.cameras.manual_frame``),
  the frame the models predict in

plus ``index.parquet`` (``FEATURES_INDEX``) and ``token_pca.pt``, the projection of the
tokens that the models read (``token_pca.py``). Encoding is resumable: an
assembly whose cache file exists with the same encoder settings is skipped.
A cache file holds plain tensors, lists, dicts, strings and numbers and is read
with ``torch.load(weights_only=True)``: nothing in it can run code. A file that
does not load so (an older version's, with a numpy frame) is re-encoded by the
features stage and refused, naming that stage, by the readers.
"""

from __future__ import annotations

import hashlib
import logging
import pickle
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from ..io import schema
from ..manuals.cameras import manual_frame
from . import token_pca
from .diagrams import choose_masked_steps, difference_images, load_diagram
from .image_encoder import ImageEncoderConfig, build_image_encoder
from .text_encoder import TextEncoderConfig, build_text_encoder

log = logging.getLogger(__name__)


@dataclass
class FeaturesConfig:
    image_encoder: ImageEncoderConfig = field(default_factory=ImageEncoderConfig)
    text_encoder: TextEncoderConfig = field(default_factory=TextEncoderConfig)
    mask_steps: int = 2  # most diagrams hidden per assembly in the masked token set
    pca_channels: int = 0  # > 0: the models read the tokens' leading principal components (token_pca.py)
    seed: int = 0  # the workflow's seed (chooses the masked steps)

    @classmethod
    def from_dict(cls, d: dict | None, seed: int = 0) -> "FeaturesConfig":
        from ..config.builder import build

        d = dict(d or {})
        return build(cls, {**d, "seed": int(d.get("seed", seed))}, "features")

    def signature(self) -> dict:
        """What a cache file depends on; a mismatch means re-encoding (the projection is fit
        after encoding and changes no cache file)."""
        return {"image": asdict(self.image_encoder), "text": asdict(self.text_encoder), "mask_steps": self.mask_steps, "seed": self.seed}


def cache_path(features_dir: str | Path, assembly_id: str) -> Path:
    return Path(features_dir) / "tokens" / f"{assembly_id}.pt"


def load_cached(features_dir: str | Path, assembly_id: str) -> dict:
    path = cache_path(features_dir, assembly_id)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no cached features for {assembly_id}; run the features stage")
    cached = _safe_load(path)
    if cached is None:
        raise ValueError(f"{path}: not a plain-tensor feature cache (an older version's, damaged, or not ours), so it "
                         "is not loaded; rerun the features stage")
    return cached


def _safe_load(path: Path) -> dict | None:
    """The cache file read with ``weights_only=True``; None when it holds anything else."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError) as exc:
        log.warning("%s: not loaded as plain tensors (%s)", path, str(exc).splitlines()[0] if str(exc) else exc)
        return None


def _mask_rng(seed: int, assembly_id: str) -> np.random.Generator:
    # per assembly, independent of the order in which assemblies are encoded
    return np.random.default_rng([seed, zlib.crc32(assembly_id.encode())])


def encode_assembly(steps: pd.DataFrame, manuals_dir: Path, image_encoder, text_encoder, cfg: FeaturesConfig) -> dict:
    """Features of one assembly's steps (rows of STEPS sorted by step)."""
    size = cfg.image_encoder.size
    n = len(steps)
    has_diagram = steps.diagram_path.notna().to_numpy()
    blank = np.ones((size, size, 3), np.float32)
    diagrams = np.stack([load_diagram(manuals_dir / p, size) if ok else blank for p, ok in zip(steps.diagram_path, has_diagram)])
    visible = has_diagram.copy()
    visible_masked = visible & choose_masked_steps(n, cfg.mask_steps, _mask_rng(cfg.seed, str(steps.assembly_id.iloc[0])))

    def tokens(vis: np.ndarray, reuse: tuple[np.ndarray, torch.Tensor] | None = None) -> tuple[np.ndarray, torch.Tensor]:
        """Tokens of the difference images under visibility `vis`; steps whose
        difference image equals one in `reuse` (diffs, tokens) are not re-encoded."""
        diff = difference_images(diagrams, vis)
        todo = [j for j in range(n) if vis[j] and (reuse is None or not np.array_equal(diff[j], reuse[0][j]))]
        out = torch.zeros(n, *reuse[1].shape[1:], dtype=torch.float16) if reuse is not None else None
        if reuse is not None:
            keep = torch.as_tensor([vis[j] and j not in todo for j in range(n)])
            out[keep] = reuse[1][keep]
        bs = cfg.image_encoder.batch_size
        for i in range(0, len(todo), bs):
            idx = todo[i : i + bs]
            enc = image_encoder(diff[idx]).to(torch.float16)
            if out is None:
                out = torch.zeros(n, *enc.shape[1:], dtype=torch.float16)
            out[torch.as_tensor(idx)] = enc
        if out is None:  # no diagram shown at all: the token shape from a blank image
            out = torch.zeros(n, *image_encoder(np.zeros((1, size, size, 3), np.float32)).shape[1:], dtype=torch.float16)
        return diff, out  # hidden steps stay zero: they carry no image

    has_text = steps.text.notna().to_numpy() & (steps.text.fillna("").str.strip() != "").to_numpy()
    texts = [t if ok else "" for t, ok in zip(steps.text, has_text)]
    text = text_encoder(texts).float()
    text[torch.as_tensor(~has_text)] = 0.0
    plain = tokens(visible)
    masked = tokens(visible_masked, reuse=plain) if cfg.mask_steps > 0 else plain
    return {
        "part_ids": list(steps.part_id),
        "image": plain[1],
        "image_masked": masked[1],
        "visible": torch.as_tensor(visible),
        "visible_masked": torch.as_tensor(visible_masked),
        "text": text,
        "has_text": torch.as_tensor(has_text),
        "signature": cfg.signature(),
    }


def _inputs_fingerprint(steps, manuals_dir: Path) -> str:
    """Digest of what an assembly's features are computed from: step texts and diagram files."""
    h = hashlib.sha256()
    for text, diagram in zip(steps.text, steps.diagram_path):
        h.update(str(text).encode())
        if isinstance(diagram, str) and (manuals_dir / diagram).exists():
            h.update((manuals_dir / diagram).read_bytes())
    return h.hexdigest()[:16]


def manual_cameras(manuals_dir: Path, assembly_ids: list[str]) -> pd.DataFrame:
    """The manual's camera (rank 0 of ``camera_ranking.parquet``) of each assembly, indexed by id."""
    path = manuals_dir / "camera_ranking.parquet"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no camera ranking; rebuild the manuals stage")
    ranking = schema.read_table(path, schema.CAMERA_RANKING)
    chosen = ranking[ranking["rank"] == 0].set_index("assembly_id")
    missing = sorted(set(assembly_ids) - set(chosen.index))
    if missing:
        raise ValueError(f"{path}: no chosen camera for assemblies {missing[:5]}; rebuild the manuals stage")
    return chosen


def build_feature_cache(assembly_ids: list[str], manuals_dir: str | Path, out_dir: str | Path, cfg: FeaturesConfig,
                        device: str = "cpu", up_axis: str = "z", train_ids: list[str] | None = None) -> pd.DataFrame:
    """Encode every assembly's manual steps (resumable), write ``index.parquet`` and the token
    projection ``token_pca.pt`` (fit on the shown diagrams of `train_ids`, with
    ``cfg.pca_channels`` > 0); `up_axis` is the manuals' (``manuals.up_axis``), about which the
    manual frame turns."""
    manuals_dir, out_dir = Path(manuals_dir), Path(out_dir)
    steps_all = schema.read_table(manuals_dir / "steps.parquet", schema.STEPS)
    missing = sorted(set(assembly_ids) - set(steps_all.assembly_id))
    if missing:
        raise ValueError(f"{manuals_dir / 'steps.parquet'}: no steps for assemblies {missing[:5]}...; rebuild the manuals stage")
    cameras = manual_cameras(manuals_dir, assembly_ids)
    image_encoder = text_encoder = None
    fit_on = set(train_ids or []) if cfg.pca_channels > 0 else set()
    if cfg.pca_channels > 0 and not fit_on & set(assembly_ids):
        raise ValueError(f"features.pca_channels = {cfg.pca_channels} needs training assemblies to fit the token "
                         "projection on, and none of the assemblies is in the training split; check the dataset's splits")
    moments = token_pca.TokenMoments()
    rows = []
    for aid in tqdm(assembly_ids, desc="features", unit="assembly"):
        steps = steps_all[steps_all.assembly_id == aid].sort_values("step")
        path = cache_path(out_dir, aid)
        cached = _safe_load(path) if path.exists() else None  # an unsafe or old file is encoded afresh
        inputs = _inputs_fingerprint(steps, manuals_dir)
        if (cached is None or cached.get("signature") != cfg.signature() or cached["part_ids"] != list(steps.part_id)
                or cached.get("inputs") != inputs):
            if image_encoder is None:  # load the encoders only when something needs encoding
                image_encoder = build_image_encoder(cfg.image_encoder, device)
                text_encoder = build_text_encoder(cfg.text_encoder, device)
            cached = encode_assembly(steps, manuals_dir, image_encoder, text_encoder, cfg)
            cached["inputs"] = inputs
            cached["manual_camera"] = None  # set below
        camera = cameras.loc[aid]
        frame = [float(v) for v in manual_frame(float(camera.azimuth_deg), up_axis)]  # a list: loads weights-only
        if cached.get("manual_camera") != camera.camera or cached.get("manual_frame") != frame:
            # the camera changes no token: only the frame is (re)written
            cached["manual_camera"], cached["manual_frame"] = str(camera.camera), frame
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".pt.tmp")
            torch.save(cached, tmp)
            tmp.replace(path)
        if aid in fit_on:
            moments.add(cached["image"], cached["visible"])
        n_missing_img = int((~cached["visible"]).sum())
        if n_missing_img:
            log.warning("%s: %d step(s) have no diagram; encoded as hidden steps", aid, n_missing_img)
        rows.append(
            {
                "assembly_id": aid,
                "n_steps": len(steps),
                "path": str(path.relative_to(out_dir)),
                "image_encoder": cfg.image_encoder.kind,
                "text_encoder": cfg.text_encoder.kind,
                "n_tokens": int(cached["image"].shape[1]),
                "image_dim": int(cached["image"].shape[2]),
                "text_dim": int(cached["text"].shape[1]),
                "missing_diagrams": n_missing_img,
                "missing_texts": int((~cached["has_text"]).sum()),
            }
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.pca_channels > 0:
        pca = moments.fit(cfg.pca_channels)
        log.info("token projection: %d of %d channels keep %.1f %% of the variance of %d training tokens",
                 pca["channels"], pca["basis"].shape[0], 100 * float(pca["explained"].sum()) / pca["total_variance"],
                 pca["n_tokens"])
    else:
        pca = token_pca.identity()
    token_pca.save(pca, out_dir)
    index = pd.DataFrame(rows)
    schema.write_table(index, out_dir / "index.parquet", schema.FEATURES_INDEX)
    return index
