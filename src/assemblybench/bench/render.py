"""Renderer throughput, for the bench stage."""

from __future__ import annotations

import time

import numpy as np
import trimesh

from ..manuals.cameras import frame_camera, isometric_cameras
from ..manuals.render import LineArtRenderer, LineStyle
from . import BenchConfig


def bench_scene(n_parts: int = 8, seed: int = 0) -> list[trimesh.Trimesh]:
    """A plate with bolts and washers-like cylinders, a few thousand triangles,
    in the size range of the default dataset's assemblies."""
    rng = np.random.default_rng(seed)
    meshes = [trimesh.creation.box((0.2, 0.12, 0.01))]
    for i in range(n_parts - 1):
        m = trimesh.creation.cylinder(0.006, 0.04, sections=6 if i % 2 else 32)
        m.apply_translation((rng.uniform(-0.08, 0.08), rng.uniform(-0.05, 0.05), 0.025))
        meshes.append(m)
    return meshes


def bench_render(
    sizes: tuple[int, ...] = (224, 512),
    n_diagrams: int = 16,
    meshes: list[trimesh.Trimesh] | None = None,
    style: LineStyle | None = None,
) -> dict:
    """Diagrams per second at each output size (line art + segmentation, one
    camera, growing step prefixes), after one warm-up render.

    Returns {"diagrams_per_s_<size>": float, "ms_per_diagram_<size>": float,
    "n_triangles": int, "gl_renderer": str}.
    """
    meshes = meshes if meshes is not None else bench_scene()
    camera = isometric_cameras()[0]
    framing = frame_camera(camera, np.vstack([m.vertices for m in meshes]))
    out: dict = {"n_triangles": int(sum(len(m.faces) for m in meshes))}
    with LineArtRenderer(style) as renderer:
        out["gl_renderer"] = renderer.ctx.info.get("GL_RENDERER", "")
        renderer.set_meshes(meshes)
        n = len(meshes)
        for size in sizes:
            renderer.draw(framing, size)  # warm-up: shader compile, framebuffer
            start = time.perf_counter()
            for i in range(n_diagrams):
                renderer.draw(framing, size, list(range(i % n + 1)))
            elapsed = time.perf_counter() - start
            out[f"diagrams_per_s_{size}"] = n_diagrams / elapsed
            out[f"ms_per_diagram_{size}"] = 1000 * elapsed / n_diagrams
    return out


def render_table(bench: BenchConfig):
    """The bench-render table (metric, value) for the config's ``bench:`` section."""
    import pandas as pd

    sizes = tuple(int(s) for s in bench.render_sizes)
    result = bench_render(sizes=sizes, n_diagrams=int(bench.render_diagrams))
    rows = [{"metric": "triangles in the scene", "value": result["n_triangles"]}]
    for size in sizes:
        rows += [{"metric": f"diagrams per second, {size} px", "value": result[f"diagrams_per_s_{size}"]},
                 {"metric": f"ms per diagram, {size} px", "value": result[f"ms_per_diagram_{size}"]}]
    table = pd.DataFrame(rows)
    table["value"] = table["value"].map(lambda v: f"{v:.4g}")
    table.loc[len(table)] = {"metric": "OpenGL renderer", "value": result["gl_renderer"]}
    return table
