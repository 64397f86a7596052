"""The chat-completions writer against a stub server on 127.0.0.1 (no other network)."""

import base64
import io
import json
import threading
from http.server import BaseHTTPRequestHandler, HTTPServer

import numpy as np
import pytest
from PIL import Image

from assemblybench.manuals.step_geometry import StepGeometry
from assemblybench.manuals.writers import (
    NAMING_PROMPT,
    STEP_PROMPT,
    ChatCompletionsWriter,
    ChatConfig,
    ManualContext,
    make_writer,
    parse_json_answer,
)


class Stub(BaseHTTPRequestHandler):
    requests: list = []
    answers: list = []

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        Stub.requests.append({"path": self.path, "auth": self.headers.get("Authorization"), "body": body})
        content = Stub.answers.pop(0)
        payload = json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)

    def log_message(self, *args):
        pass


@pytest.fixture
def stub_server():
    server = HTTPServer(("127.0.0.1", 0), Stub)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    Stub.requests, Stub.answers = [], []
    yield f"http://127.0.0.1:{server.server_address[1]}/v1"
    server.shutdown()
    server.server_close()


def fake_diagram(step, camera, size):
    """Part j is a square at column 8 j; parts 0..step drawn."""
    image = np.full((size, size), 255, np.uint8)
    seg = np.full((size, size), -1, np.int32)
    for j in range(step + 1):
        seg[4:10, 8 * j + 2 : 8 * j + 8] = j
        image[4, 8 * j + 2 : 8 * j + 8] = 0
    return image, seg


def context():
    geos = [StepGeometry(0, 0), StepGeometry(1, 1, [0], "into", "above"), StepGeometry(2, 2, [0], "into", "above")]
    return ManualContext("a", np.array([0, 1, 1]), ["block", "pin"], geos, seed=0, diagram=fake_diagram,
                         chosen_camera=3, best_camera_per_part=np.array([0, 1, 2]), image_size=32)  # fmt: skip


def decode(url):
    assert url.startswith("data:image/png;base64,")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))))


def test_writer_sends_paper_prompts_with_images_and_parses_json(stub_server, monkeypatch):
    monkeypatch.setenv("TEST_KEY", "secret")
    Stub.answers = [
        'The part is a cube.\n```json\n{\n  "name": "Base Blocks"\n}\n```',
        '```json\n{"name": "Left Pin"}\n```',
        '{"text": "Place the base block on the table."}',
        'Thinking...\n```json\n{"text": "Insert the pin into the base block."}\n```',
        '```json\n{"text": "Insert another pin."}\n```',
    ]
    writer = ChatCompletionsWriter(ChatConfig(base_url=stub_server, model="stub-model", api_key_env="TEST_KEY"))
    ctx = context()
    names = writer.name_groups(ctx)
    texts = writer.write_steps(ctx, names)
    assert names == ["base block", "pin"]  # singular, no orientation word
    assert texts == ["Place the base block on the table.", "Insert the pin into the base block.", "Insert another pin."]
    assert len(Stub.requests) == 5
    first, second = Stub.requests[0], Stub.requests[1]
    assert first["path"] == "/v1/chat/completions" and first["auth"] == "Bearer secret"
    assert first["body"]["model"] == "stub-model"
    content = first["body"]["messages"][0]["content"]
    assert content[0]["text"] == NAMING_PROMPT.format(existing_names="none")
    assert "Avoid existing part names: none" in content[0]["text"] and '"name": "Feet"' in content[0]["text"]
    assert len(content) == 3  # prompt + first-step and final diagrams; the block has no similar parts
    highlighted = decode(content[1]["image_url"]["url"])
    assert highlighted.shape == (32, 32, 3) and (highlighted[6, 4] != highlighted[6, 4][0]).any()  # coloured
    content = second["body"]["messages"][0]["content"]
    assert "Avoid existing part names: base block" in content[0]["text"]
    assert len(content) == 4  # the pin has a similar part: a third image
    step = Stub.requests[3]["body"]["messages"][0]["content"]
    assert step[0]["text"] == STEP_PROMPT and len(step) == 3


def test_unparseable_answer_is_a_clear_error():
    with pytest.raises(ValueError, match="no json object"):
        parse_json_answer("I cannot say.", "name")


def test_missing_server_url_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(ValueError, match="base_url"):
        make_writer("openai", ChatConfig())
    assert make_writer("template").__class__.__name__ == "TemplateWriter"


def test_build_with_chat_writer_uses_rendered_diagrams(stub_server, tmp_path):
    import trimesh

    from assemblybench.io.dataset import AssemblyRecord
    from assemblybench.manuals.build import build_assembly
    from assemblybench.manuals.config import ManualsConfig
    from assemblybench.manuals.render import LineArtRenderer

    T = 12
    base, peg = trimesh.creation.box((0.1, 0.1, 0.02)), trimesh.creation.box((0.02, 0.02, 0.05))
    traj = np.zeros((2, T, 7))
    traj[..., 0] = 1.0
    traj[1, :, 6] = np.linspace(0.2, 0.035, T)
    record = AssemblyRecord("toy", "train", 10.0, ["base", "peg"], [None, None], [None, None], np.array([0, 1]),
                            ["stationary", "translational"], [base, peg], np.zeros((2, 8, 3)), traj)  # fmt: skip
    Stub.answers = ['{"name": "Base"}', '{"name": "Peg"}', '{"text": "Lay the base down."}', '{"text": "Put the peg on the base."}']
    cfg = ManualsConfig(sizes=[64], table_size=64, score_size=64, writer="openai")
    writer = make_writer("openai", ChatConfig(base_url=stub_server, api_key_env="NO_SUCH_KEY"))
    with LineArtRenderer(cfg.line_style()) as renderer:
        manual = build_assembly(record, cfg, tmp_path, renderer, writer)
    assert [s["text"] for s in manual.steps] == ["Lay the base down.", "Put the peg on the base."]
    assert [p["name"] for p in manual.part_names] == ["base", "peg"] and manual.part_names[0]["source"] == "vlm"
    first_image = decode(Stub.requests[0]["body"]["messages"][0]["content"][1]["image_url"]["url"])
    assert first_image.shape == (64, 64, 3) and (first_image < 128).any()  # a real line drawing
    assert Stub.requests[0]["auth"] is None  # no key in the environment: no header
