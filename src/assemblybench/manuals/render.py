"""Headless line-art renderer: IKEA-style black lines on white, no shading.

One OpenGL pass (moderngl, EGL backend, works on Mesa's software rasteriser)
draws every visible part with flat face normals and writes, per pixel, the
view-space normal, the part index and the depth. A second pass (a full-screen
fragment shader) finds the lines on that G-buffer, so hidden lines are removed
for free; `line_mask` is the same test in numpy, kept as the reference:

* part boundaries: the part index changes between neighbours (this includes the
  outer silhouette against the background);
* creases: the angle between neighbouring normals exceeds `crease_deg`;
* occluding contours inside one part: the depth of a neighbour differs from the
  depth predicted by this pixel's tangent plane, from both sides, by more than
  `depth_tol` (a fraction of the picture's width).

The G-buffer is rendered at `supersample` times the output size and the line
mask is box-filtered down, which gives clean anti-aliased lines of about
`line_width` output pixels (at least one fully black pixel across every line).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from .cameras import Framing

VERTEX_SHADER = """
#version 330
uniform mat4 mvp;
in vec3 in_pos;
in vec3 in_normal;
out vec3 v_normal;
void main() {
    gl_Position = mvp * vec4(in_pos, 1.0);
    v_normal = in_normal;
}
"""

FRAGMENT_SHADER = """
#version 330
uniform mat3 view_rot;
uniform float part_index;
in vec3 v_normal;
out vec4 out_gbuffer;
void main() {
    vec3 n = normalize(view_rot * v_normal);
    // view coordinates: z points into the scene; a visible face looks back (n.z < 0)
    if (!gl_FrontFacing) { n = -n; }
    if (n.z > 0.0) { n = -n; }
    out_gbuffer = vec4(n, part_index + 1.0);
}
"""


MAX_PARTS = 2047  # part index + 1 is stored exactly in a half float


# Second pass: the same line tests as `line_mask`, one fragment per G-buffer texel.
QUAD_VERTEX_SHADER = """
#version 330
void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
"""

LINE_FRAGMENT_SHADER = """
#version 330
uniform sampler2D gbuffer;
uniform sampler2D depth;
uniform float cos_crease;
uniform float depth_tol;
uniform float pixel_size;
uniform float near;
uniform float span;
out vec2 out_line;  // (1 * edge to the right + 2 * edge below, part index + 1)

// texel b is a's neighbour; d = (dx, dy) world offset from a to b in the picture
bool edge(ivec2 a, ivec2 b, vec2 d) {
    vec4 ga = texelFetch(gbuffer, a, 0);
    vec4 gb = texelFetch(gbuffer, b, 0);
    if (ga.w != gb.w) return true;
    if (ga.w < 0.5) return false;
    if (dot(ga.xyz, gb.xyz) < cos_crease) return true;
    float za = near + texelFetch(depth, a, 0).r * span;
    float zb = near + texelFetch(depth, b, 0).r * span;
    float sa = -(ga.x * d.x + ga.y * d.y) / min(ga.z, -0.05);
    float sb = -(gb.x * d.x + gb.y * d.y) / min(gb.z, -0.05);
    return abs(zb - za - sa) > depth_tol && abs(za - zb + sb) > depth_tol;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 n = textureSize(gbuffer, 0);
    // only the pairs (p, right neighbour) and (p, neighbour below); the caller marks
    // both pixels of each. GL rows go up: the picture's "one row down" is y - 1
    float code = 0.0;
    if (p.x + 1 < n.x && edge(p, p + ivec2(1, 0), vec2(pixel_size, 0.0))) code += 1.0;
    if (p.y > 0 && edge(p, p - ivec2(0, 1), vec2(0.0, -pixel_size))) code += 2.0;
    out_line = vec2(code, texelFetch(gbuffer, p, 0).w);
}
"""


@dataclass
class GBuffer:
    """Per-pixel render result, row 0 at the top of the picture."""

    normal: np.ndarray  # (H, W, 3) view-space unit normals, zero on background
    part: np.ndarray  # (H, W) int32 part index, -1 on background
    depth: np.ndarray  # (H, W) float32 depth along the view direction, world units; inf on background
    pixel_size: float  # world length of one pixel


@dataclass
class LineStyle:
    crease_deg: float = 35.0
    depth_tol: float = 0.004  # fraction of the picture's width
    supersample: int = 2
    line_width: float = 1.0  # output pixels


def _flat_triangles(mesh: trimesh.Trimesh) -> np.ndarray:
    """(3F, 6) float32 vertex rows (position, face normal), one triangle per face."""
    faces = np.asarray(mesh.faces)
    verts = np.asarray(mesh.vertices, float)
    tri = verts[faces]  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    keep = length[:, 0] > 0
    normals = normals[keep] / length[keep]
    tri = tri[keep]
    rows = np.concatenate([tri, np.repeat(normals[:, None], 3, axis=1)], axis=2)
    return rows.reshape(-1, 6).astype(np.float32)


class LineArtRenderer:
    """Owns one headless GL context; upload an assembly's world meshes once with
    `set_meshes`, then render any subset of them from any framing."""

    def __init__(self, style: LineStyle | None = None):
        import moderngl  # imported here so importing the package needs no GL

        self.style = style or LineStyle()
        try:
            self.ctx = moderngl.create_standalone_context(backend="egl")
        except Exception as exc:  # pragma: no cover - depends on the machine
            raise RuntimeError(
                "cannot create a headless OpenGL context (moderngl, EGL backend): "
                f"{exc}. Install the system packages libegl1 libegl-mesa0 libgl1-mesa-dri."
            ) from exc
        self.program = self.ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.line_program = self.ctx.program(vertex_shader=QUAD_VERTEX_SHADER, fragment_shader=LINE_FRAGMENT_SHADER)
        self.line_program["gbuffer"].value = 0
        self.line_program["depth"].value = 1
        self._quad = self.ctx.vertex_array(self.line_program, [])
        self._vaos: list = []
        self._fbos: dict[int, tuple] = {}
        self._line_fbos: dict[int, tuple] = {}

    def release(self) -> None:
        for vao, vbo in self._vaos:
            if vao is not None:
                vao.release()
                vbo.release()
        for fbo, color, depth in self._fbos.values():
            fbo.release()
            color.release()
            depth.release()
        for fbo, tex in self._line_fbos.values():
            fbo.release()
            tex.release()
        self._quad.release()
        self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def set_meshes(self, meshes: list[trimesh.Trimesh]) -> None:
        """Upload world-frame meshes; their list index is the part index in the G-buffer.
        A mesh without any non-degenerate triangle is kept as an empty slot."""
        if len(meshes) > MAX_PARTS:
            raise ValueError(f"{len(meshes)} parts: the part buffer holds at most {MAX_PARTS}")
        for vao, vbo in self._vaos:
            if vao is not None:
                vao.release()
                vbo.release()
        self._vaos = []
        for mesh in meshes:
            rows = _flat_triangles(mesh) if len(mesh.faces) else np.zeros((0, 6), np.float32)
            if len(rows) == 0:
                self._vaos.append((None, None))
                continue
            vbo = self.ctx.buffer(rows.tobytes())
            vao = self.ctx.vertex_array(self.program, [(vbo, "3f 3f", "in_pos", "in_normal")])
            self._vaos.append((vao, vbo))

    def _framebuffer(self, size: int):
        if size not in self._fbos:
            # half floats: normals need no more, and part index + 1 is exact up to 2048
            color = self.ctx.texture((size, size), 4, dtype="f2")
            depth = self.ctx.depth_texture((size, size))
            depth.compare_func = ""  # read as plain values in the line pass
            fbo = self.ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            self._fbos[size] = (fbo, color, depth)
        return self._fbos[size]

    def gbuffer(self, framing: Framing, size: int, visible: list[int] | None = None) -> GBuffer:
        """Render parts `visible` (default all) into a `size` x `size` G-buffer."""
        color, depth_tex = self._render(framing, size, visible)
        buf = np.frombuffer(color.read(), dtype=np.float16).astype(np.float32).reshape(size, size, 4)[::-1]
        dbuf = np.frombuffer(depth_tex.read(), dtype=np.float32).reshape(size, size)[::-1]
        part = (buf[..., 3] + np.float32(0.5)).astype(np.int32) - 1
        fg = part >= 0
        near, span = np.float32(framing.near), np.float32(framing.far - framing.near)
        depth = np.where(fg, near + dbuf * span, np.float32(np.inf))
        return GBuffer(
            normal=buf[..., :3],
            part=part,
            depth=depth,
            pixel_size=framing.pixel_size(size),
        )

    def _render(self, framing: Framing, size: int, visible: list[int] | None):
        import moderngl

        fbo, color, depth_tex = self._framebuffer(size)
        fbo.use()
        self.ctx.viewport = (0, 0, size, size)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        M = framing.matrix()
        r, u, f = framing.camera.basis()
        view_rot = np.stack([r, u, f])  # world -> view rows
        self.program["mvp"].write(M.T.astype("f4").tobytes())  # GL wants column-major
        self.program["view_rot"].write(view_rot.T.astype("f4").tobytes())
        indices = range(len(self._vaos)) if visible is None else visible
        for i in indices:
            vao, _ = self._vaos[i]
            if vao is None:
                continue
            self.program["part_index"].value = float(i)
            vao.render(moderngl.TRIANGLES)
        return color, depth_tex

    def part_index_map(self, framing: Framing, size: int, visible: list[int] | None = None) -> np.ndarray:
        """(size, size) int32 part index per pixel, -1 on background (for pixel counts)."""
        color, _ = self._render(framing, size, visible)
        alpha = np.frombuffer(color.read(), dtype=np.float16).reshape(size, size, 4)[::-1, :, 3]
        return alpha.astype(np.int32) - 1  # exact small integers in half floats

    def draw(self, framing: Framing, size: int, visible: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Line-art diagram and its segmentation at output `size`.

        Returns (image, segmentation): image (size, size) uint8, 255 white paper and
        0 black ink; segmentation (size, size) int32 part index, -1 background,
        taken exactly (no averaging) from the supersampled part buffer.
        """
        s = self.style.supersample
        lines, part = self.lines(framing, size * s, visible)
        # a boundary marks the pixels on both sides (2 px); one more makes sure every
        # line covers at least one whole output pixel, whatever its alignment
        grow = max(0, int(round(self.style.line_width * s + 1)) - 2)
        lines = _grow(lines, grow)
        ink = lines.reshape(size, s, size, s).sum(axis=(1, 3), dtype=np.uint16)
        image = (255 - (ink * 255 + (s * s) // 2) // (s * s)).astype(np.uint8)
        segmentation = part[s // 2 :: s, s // 2 :: s]
        return image, segmentation

    def lines(self, framing: Framing, size: int, visible: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(line mask, part index map) at `size`, the line tests of `line_mask` run
        on the GPU (or Mesa's rasteriser) over the G-buffer, which never leaves it."""
        import moderngl

        color, depth_tex = self._render(framing, size, visible)
        if size not in self._line_fbos:
            tex = self.ctx.texture((size, size), 2, dtype="f2")
            self._line_fbos[size] = (self.ctx.framebuffer(color_attachments=[tex]), tex)
        fbo, tex = self._line_fbos[size]
        fbo.use()
        self.ctx.disable(moderngl.DEPTH_TEST)
        color.use(location=0)
        depth_tex.use(location=1)
        prog = self.line_program
        prog["cos_crease"].value = float(np.cos(np.radians(self.style.crease_deg)))
        prog["depth_tol"].value = float(self.style.depth_tol * 2 * framing.half)
        prog["pixel_size"].value = float(framing.pixel_size(size))
        prog["near"].value = float(framing.near)
        prog["span"].value = float(framing.far - framing.near)
        self._quad.render(moderngl.TRIANGLES, vertices=3)
        out = np.frombuffer(tex.read(), dtype=np.float16).reshape(size, size, 2)[::-1]
        code = out[..., 0].astype(np.uint8)
        right, below = (code & 1).astype(bool), (code & 2).astype(bool)
        lines = right | below
        lines[:, 1:] |= right[:, :-1]
        lines[1:, :] |= below[:-1, :]
        return lines, out[..., 1].astype(np.int32) - 1


def line_mask(g: GBuffer, crease_deg: float, depth_tol: float) -> np.ndarray:
    """(H, W) bool: pixels on a part boundary, a crease or an occluding contour.

    For neighbours p, q (q one pixel to the right: dx = +pixel; q one row down:
    dy = -pixel) the tangent plane of p predicts
        z_q ~ z_p - (n_x dx + n_y dy) / n_z,
    and the pair is a depth discontinuity when both p's prediction of q and q's
    prediction of p miss by more than `depth_tol` world units.
    """
    part = g.part
    fg = part >= 0
    nx, ny, nz = (g.normal[..., i] for i in range(3))
    z = np.where(fg, g.depth, np.float32(0.0)).astype(np.float32, copy=False)
    inv_nz = 1.0 / np.minimum(nz, -0.05)  # grazing faces: bound the slope, never divide by 0
    # depth change predicted by each pixel's tangent plane for one step right / one row down
    step_x = -nx * inv_nz * np.float32(g.pixel_size)
    step_y = ny * inv_nz * np.float32(g.pixel_size)
    cos_crease = np.float32(np.cos(np.radians(crease_deg)))
    tol = np.float32(depth_tol)
    lines = np.zeros(part.shape, bool)
    for step, (p_sl, q_sl) in (
        (step_x, ((slice(None), slice(None, -1)), (slice(None), slice(1, None)))),
        (step_y, ((slice(None, -1), slice(None)), (slice(1, None), slice(None)))),
    ):
        pp, pq = part[p_sl], part[q_sl]
        boundary = pp != pq
        same = ~boundary & fg[p_sl]
        dot = nx[p_sl] * nx[q_sl] + ny[p_sl] * ny[q_sl] + nz[p_sl] * nz[q_sl]
        crease = dot < cos_crease
        zp, zq = z[p_sl], z[q_sl]
        contour = (np.abs(zq - zp - step[p_sl]) > tol) & (np.abs(zp - zq + step[q_sl]) > tol)
        edge = boundary | (same & (crease | contour))
        lines[p_sl] |= edge
        lines[q_sl] |= edge
    return lines


def _grow(mask: np.ndarray, steps: int) -> np.ndarray:
    """Thicken lines by `steps` pixels towards the right and the bottom."""
    out = mask.copy()
    for _ in range(steps):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:, 1:] |= out[:, :-1]
        out = grown
    return out


def difference_image(prev: np.ndarray | None, cur: np.ndarray) -> np.ndarray:
    """|I_prev - I_cur| of two uint8 diagrams (255 = white paper), as uint8.

    The unchanged paper is 0 (black) and the strokes that appear or disappear
    between the two steps are bright. Step 0 has no previous diagram: pass
    `prev=None` and it is compared with a blank (all white) page, so its
    difference image is the first diagram's ink, 255 - I_0.
    """
    cur = np.asarray(cur)
    if prev is None:
        prev = np.full_like(cur, 255)
    if prev.shape != cur.shape:
        raise ValueError(f"diagrams differ in shape: {prev.shape} vs {cur.shape}")
    return np.abs(prev.astype(np.int16) - cur.astype(np.int16)).astype(np.uint8)
