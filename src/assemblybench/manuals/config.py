"""`ManualsConfig`: the `manuals:` section of the config, as a dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from .render import LineStyle
from .writers import ChatConfig


@dataclass
class ManualsConfig:
    seed: int = 0  # the workflow seed; varies the wording of the step texts
    sizes: list[int] = field(default_factory=lambda: [224, 512])  # output diagram sizes (px, square)
    table_size: int = 224  # the size whose paths go into steps.parquet
    score_size: int = 224  # resolution of the pixel counts for the camera choice
    azimuths_deg: list[float] = field(default_factory=lambda: [45.0, 135.0, 225.0, 315.0])
    elevations_deg: list[float] = field(default_factory=lambda: [35.264, -35.264])
    up_axis: str = "z"
    margin: float = 0.06  # white border, fraction of the half picture
    crease_deg: float = 35.0
    depth_tol: float = 0.004
    supersample: int = 2
    line_width: float = 1.0
    visibility_lambda: float = 0.05
    keep_all_cameras: bool = False  # also write the diagrams of every camera
    group_tol: float = 0.05  # relative extent tolerance for similar parts
    contact_frac: float = 0.02  # contact distance, fraction of the assembly's size
    twist_min_deg: float = 15.0  # smaller turns are not mentioned
    writer: str = "template"  # "template" or "openai"
    llm: ChatConfig = field(default_factory=ChatConfig)
    workers: int = 1  # processes; how, not what, is built (not in the cache's fingerprint)

    @classmethod
    def from_dict(cls, section: dict | None, seed: int = 0) -> "ManualsConfig":
        """From the config's `manuals:` section; `seed` is the workflow's top-level seed."""
        from ..config.builder import build

        cfg = build(cls, section, "manuals", seed=seed)
        if cfg.table_size not in cfg.sizes:
            raise ValueError(f"config manuals.table_size={cfg.table_size} must be one of manuals.sizes={cfg.sizes}")
        return cfg

    def line_style(self) -> LineStyle:
        return LineStyle(self.crease_deg, self.depth_tol, self.supersample, self.line_width)

    def to_dict(self) -> dict:
        return asdict(self)
