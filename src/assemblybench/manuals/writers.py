"""Instruction writers: who names the part groups and writes the step texts.

`TemplateWriter` (the default) uses the geometric names and `text.step_sentence`;
it needs no network. `ChatCompletionsWriter` asks an OpenAI-compatible
chat-completions server, with the appendix's two prompts verbatim and the
rendered diagrams as base64 PNG data URLs, and parses the json in the answer.
A plain ``http://`` server not on this machine gets a warning (the key and the
diagrams would travel unencrypted); only 429 and 5xx answers, timeouts and
dropped connections are retried, another 4xx stops at once with the server's reason.
"""

from __future__ import annotations

import base64
import io
import ipaddress
import json
import logging
import os
import re
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from .names import clean_name
from .step_geometry import StepGeometry
from .text import step_sentence

log = logging.getLogger(__name__)

NAMING_PROMPT = """You are a product design assistant who write user manuals.
You should name the colored component in the first image.
In the second image, you are given the final assembled model with your focus component colored.
In the third image, all similar components are colored for your reference. You should give a general name (in singular form) for all these similar components.

- Adopt one name. Don't include multiple choices.
- Don't include color into names.
- Avoid using oriental words such as left, right, horizontal.
- Avoid existing part names: {existing_names}

Think in steps and finalize your answer in json.
Example output:
```json
{{
  "name": "Feet"
}}
```
```json
{{
  "name": "Connector Bar"
}}
```"""

STEP_PROMPT = """You are a product design assistant who write user manuals.
You should describe the assembly step of the first image, which involves only one component highlighted in color.
The names of the current component and previous components are shown in the second image as a reference.

- Just describe the current assembly step.
- Don't include instructions for previous steps and components.
- Correct the incorrect plural form of the component name if any.
- Don't subdivide the current step into multiple sub-steps.
- Avoid words like "as shown in the image" or "as illustrated".
- Don't include color in your description.


Think in steps and finalize your answer in json.
Example output:
```json
{
  "text": "your description here"
}
```"""

PALETTE = np.array(
    [[230, 25, 75], [60, 180, 75], [0, 130, 200], [245, 130, 48], [145, 30, 180], [70, 240, 240],
     [240, 50, 230], [210, 245, 60], [0, 128, 128], [170, 110, 40], [128, 0, 0], [0, 0, 128]]
)  # fmt: skip
HIGHLIGHT = np.array([230, 25, 75])


@dataclass
class ManualContext:
    """What a writer may look at for one assembly."""

    assembly_id: str
    groups: np.ndarray  # (N,) group per part, assembly order
    geometric_names: list[str]  # one per group, from `names.name_parts`
    geometries: list[StepGeometry]
    seed: int
    # diagram(step, camera, size) -> (uint8 image, int32 segmentation, -1 background)
    diagram: Callable[[int, int, int], tuple[np.ndarray, np.ndarray]] | None = None
    chosen_camera: int = 0
    best_camera_per_part: np.ndarray | None = None  # (N,) camera with most pixels of the part
    image_size: int = 512


class InstructionWriter(Protocol):
    def name_groups(self, ctx: ManualContext) -> list[str]: ...

    def write_steps(self, ctx: ManualContext, group_names: list[str]) -> list[str]: ...


class TemplateWriter:
    """Geometric names; one seeded templated sentence per step."""

    @staticmethod
    def _target_phrase(ctx: ManualContext, target: int, moving_group: int, group_names: list[str]) -> str:
        """A placed part's name; "the first <name>" / "the other <name>" when it is of
        the moving part's own group, so "another washer next to the washer" cannot happen."""
        tg = int(ctx.groups[target])
        if tg != moving_group:
            return group_names[tg]
        first = int(np.flatnonzero(ctx.groups == tg)[0])
        return f"the {'first' if target == first else 'other'} {group_names[tg]}"

    def name_groups(self, ctx: ManualContext) -> list[str]:
        return list(ctx.geometric_names)

    def write_steps(self, ctx: ManualContext, group_names: list[str]) -> list[str]:
        rng = np.random.default_rng(ctx.seed)
        seen: set[int] = set()
        texts = []
        for geo in ctx.geometries:
            g = int(ctx.groups[geo.part])
            targets = [self._target_phrase(ctx, t, g, group_names) for t in geo.targets]
            texts.append(step_sentence(geo, group_names[g], targets, rng, repeat=g in seen))
            seen.add(g)
        return texts


# ------------------------------------------------------------------ images for a VLM


def highlight(image: np.ndarray, segmentation: np.ndarray, parts, colours=None) -> np.ndarray:
    """RGB copy of a line diagram with `parts` filled in colour (lines stay dark)."""
    rgb = np.repeat(image[..., None].astype(float) / 255, 3, axis=2)
    out = np.full(rgb.shape, 255.0) * rgb
    for n, p in enumerate(parts):
        colour = HIGHLIGHT if colours is None else colours[n]
        mask = segmentation == p
        out[mask] = rgb[mask] * (0.35 * 255 + 0.65 * np.asarray(colour, float))
    return np.clip(out, 0, 255).astype(np.uint8)


def labelled(image: np.ndarray, segmentation: np.ndarray, parts: list[int], labels: list[str]) -> np.ndarray:
    """All `parts` in palette colours, each labelled with its name at its pixel centroid."""
    from PIL import Image, ImageDraw

    colours = [PALETTE[i % len(PALETTE)] for i in range(len(parts))]
    rgb = Image.fromarray(highlight(image, segmentation, parts, colours))
    draw = ImageDraw.Draw(rgb)
    for p, label in zip(parts, labels):
        ys, xs = np.nonzero(segmentation == p)
        if len(xs):
            draw.text((float(xs.mean()), float(ys.mean())), label, fill=(0, 0, 0), anchor="mm", stroke_width=2, stroke_fill=(255, 255, 255))
    return np.asarray(rgb)


def png_data_url(rgb: np.ndarray) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def parse_json_answer(content: str, key: str) -> str:
    """The `key` of the last json object in a model answer (fenced or bare)."""
    blocks = re.findall(r"```(?:json)?\s*(\{.*?\})\s*```", content, flags=re.S) or re.findall(r"\{[^{}]*\}", content, flags=re.S)
    for block in reversed(blocks):
        try:
            value = json.loads(block).get(key)
        except (json.JSONDecodeError, AttributeError):
            continue
        if isinstance(value, str) and value.strip():
            return value.strip()
    raise ValueError(f"no json object with a {key!r} string in the answer: {content[:200]!r}")


# ------------------------------------------------------------------ chat-completions client


@dataclass
class ChatConfig:
    base_url: str | None = None  # e.g. https://api.openai.com/v1; else $OPENAI_BASE_URL
    model: str = "gpt-4.1"
    api_key_env: str = "OPENAI_API_KEY"
    base_url_env: str = "OPENAI_BASE_URL"
    timeout_s: float = 60.0
    max_retries: int = 2
    temperature: float = 0.0


def retryable(status: int) -> bool:
    """HTTP answers worth asking again: rate limits (429) and server errors (5xx); other 4xx are final."""
    return status == 429 or 500 <= status < 600


def is_loopback(host: str | None) -> bool:
    """`host` is this machine (localhost, 127.0.0.0/8, ::1)."""
    if not host:
        return False
    if host.lower() in ("localhost", "localhost.localdomain") or host.lower().endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class ChatCompletionsWriter:
    """Names and step texts from an OpenAI-compatible /chat/completions endpoint."""

    def __init__(self, cfg: ChatConfig):
        self.cfg = cfg
        self.base_url = (cfg.base_url or os.environ.get(cfg.base_url_env) or "").rstrip("/")
        if not self.base_url:
            raise ValueError(
                f"manuals.llm.base_url is empty and ${cfg.base_url_env} is not set: give the server's URL "
                "(e.g. https://api.openai.com/v1) or use manuals.writer: template"
            )
        self.api_key = os.environ.get(cfg.api_key_env, "")
        url = urllib.parse.urlsplit(self.base_url)
        if url.scheme == "http" and not is_loopback(url.hostname):
            # a server on this machine (a local vLLM, a test stub) is fine over http: nothing leaves the host
            what = f"the API key (${cfg.api_key_env}) and the diagrams" if self.api_key else "the diagrams"
            log.warning("manuals.llm.base_url %s is plain http: %s go unencrypted to %s; use https", self.base_url,
                        what, url.hostname)

    def chat(self, prompt: str, images: list[np.ndarray]) -> str:
        content = [{"type": "text", "text": prompt}]
        content += [{"type": "image_url", "image_url": {"url": png_data_url(im)}} for im in images]
        body = json.dumps(
            {"model": self.cfg.model, "temperature": self.cfg.temperature, "messages": [{"role": "user", "content": content}]}
        ).encode()
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        last: Exception | None = None
        for attempt in range(self.cfg.max_retries + 1):
            request = urllib.request.Request(self.base_url + "/chat/completions", data=body, headers=headers, method="POST")
            try:
                with urllib.request.urlopen(request, timeout=self.cfg.timeout_s) as response:
                    answer = json.loads(response.read())
                return answer["choices"][0]["message"]["content"]
            except urllib.error.HTTPError as exc:
                if not retryable(exc.code):  # the request itself is wrong (key, model, size): asking again cannot help
                    detail = exc.read()[:300].decode("utf-8", "replace")
                    raise RuntimeError(f"chat-completions request to {self.base_url} refused: HTTP {exc.code} "
                                       f"{exc.reason}: {detail}") from exc
                last = exc
            except (urllib.error.URLError, TimeoutError, KeyError, json.JSONDecodeError) as exc:
                last = exc
            if attempt < self.cfg.max_retries:
                time.sleep(min(2**attempt, 10) * 0.5)
        raise RuntimeError(f"chat-completions request to {self.base_url} failed: {last}")

    def _rgb(self, ctx: ManualContext, step: int, camera: int, parts, colours=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        image, seg = ctx.diagram(step, camera, ctx.image_size)
        return highlight(image, seg, parts, colours), image, seg

    def name_groups(self, ctx: ManualContext) -> list[str]:
        names: list[str] = []
        n = len(ctx.groups)
        for g in range(int(ctx.groups.max()) + 1):
            members = [int(p) for p in np.flatnonzero(ctx.groups == g)]
            p = members[0]
            cam = int(ctx.best_camera_per_part[p]) if ctx.best_camera_per_part is not None else ctx.chosen_camera
            images = [self._rgb(ctx, p, cam, [p])[0], self._rgb(ctx, n - 1, cam, [p])[0]]
            if len(members) > 1:
                images.append(self._rgb(ctx, n - 1, cam, members)[0])
            prompt = NAMING_PROMPT.format(existing_names=", ".join(names) if names else "none")
            name = clean_name(parse_json_answer(self.chat(prompt, images), "name"))
            base, k = name, 2
            while name in names:  # the model repeated a name: keep names unique
                name, k = f"{base} {chr(ord('A') + k - 1)}", k + 1
            names.append(name)
        return names

    def write_steps(self, ctx: ManualContext, group_names: list[str]) -> list[str]:
        texts = []
        for geo in ctx.geometries:
            image, seg = ctx.diagram(geo.step, ctx.chosen_camera, ctx.image_size)
            placed = list(range(geo.step + 1))
            first = highlight(image, seg, [geo.part])
            second = labelled(image, seg, placed, [group_names[int(ctx.groups[p])] for p in placed])
            texts.append(parse_json_answer(self.chat(STEP_PROMPT, [first, second]), "text"))
        return texts


def make_writer(kind: str, chat: ChatConfig | None = None) -> InstructionWriter:
    if kind == "template":
        return TemplateWriter()
    if kind == "openai":
        return ChatCompletionsWriter(chat or ChatConfig())
    raise ValueError(f"manuals.writer must be 'template' or 'openai', got {kind!r}")
