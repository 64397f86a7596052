#!/usr/bin/env python3
"""Wheels for an offline GPU host, in parts small enough for a size-limited copy.

    python3 scripts/gpu_wheels.py pack WHEEL_DIR OUT_DIR [--part-mib 55]
    python3 scripts/gpu_wheels.py unpack OUT_WHEEL_DIR PART_FILE_OR_DIR ...

``pack`` rewrites every wheel with its members stored uncompressed (the same names, order and
bytes, so the RECORD hashes still hold and pip installs it as before), puts them in one tar,
compresses that with xz (which, unlike a wheel's per-file deflate, finds the redundancy of a
large shared library: warp's 150 MB wheel becomes about 80 MB), and cuts the result into
``OUT_DIR/part<i>/wheels.tar.xz.<i>`` of at most ``--part-mib`` MiB each, one folder per part
so that each copy carries one folder. ``OUT_DIR/manifest.json`` lists the parts with their
SHA-256 and the wheels inside; a copy of it goes into every part folder.

``unpack`` takes the part files (or folders holding them, in any order), checks them against
the manifest found beside them, joins, decompresses and extracts the wheels into
OUT_WHEEL_DIR. Only the standard library is used, so it runs on any Python 3.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import lzma
import shutil
import sys
import tarfile
import zipfile
from pathlib import Path

MIB = 1 << 20
PART_NAME = "wheels.tar.xz"


def stored_wheel(src: Path, dst: Path) -> None:
    """`src` rewritten with every member stored (no compression), members in their order."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", compression=zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            out = zipfile.ZipInfo(info.filename, date_time=info.date_time)
            out.external_attr = info.external_attr
            out.compress_type = zipfile.ZIP_STORED
            zout.writestr(out, data)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(MIB), b""):
            h.update(block)
    return h.hexdigest()


def pack(wheel_dir: Path, out_dir: Path, part_mib: float = 55.0, preset: int = 6) -> dict:
    wheels = sorted(Path(wheel_dir).glob("*.whl"))
    if not wheels:
        raise SystemExit(f"{wheel_dir}: no wheels")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stream = out_dir / PART_NAME
    part_bytes = int(part_mib * MIB)
    with lzma.open(stream, "wb", preset=preset) as xz, tarfile.open(fileobj=xz, mode="w|") as tar:
        for wheel in wheels:
            tmp = out_dir / (wheel.name + ".stored")
            stored_wheel(wheel, tmp)
            info = tarfile.TarInfo(wheel.name)
            info.size = tmp.stat().st_size
            with open(tmp, "rb") as f:
                tar.addfile(info, f)
            tmp.unlink()
    parts = []
    with open(stream, "rb") as f:
        i = 0
        while True:
            block = f.read(part_bytes)
            if not block:
                break
            folder = out_dir / f"part{i}"
            folder.mkdir(exist_ok=True)
            path = folder / f"{PART_NAME}.{i}"
            path.write_bytes(block)
            parts.append({"file": f"part{i}/{path.name}", "bytes": len(block), "sha256": _sha256(path)})
            i += 1
    stream.unlink()
    manifest = {"parts": parts, "wheels": [w.name for w in wheels], "part_mib": part_mib}
    text = json.dumps(manifest, indent=1)
    (out_dir / "manifest.json").write_text(text)
    for p in parts:
        (out_dir / p["file"]).parent.joinpath("manifest.json").write_text(text)
    return manifest


def _part_files(items) -> list[Path]:
    files = []
    for item in map(Path, items):
        files += sorted(item.glob(f"{PART_NAME}.*")) if item.is_dir() else [item]
    return files


def unpack(out_dir: Path, items) -> list[Path]:
    files = _part_files(items)
    if not files:
        raise SystemExit("no parts given")
    manifests = [f.parent / "manifest.json" for f in files if (f.parent / "manifest.json").exists()]
    if not manifests:
        raise SystemExit("no manifest.json beside the parts")
    manifest = json.loads(manifests[0].read_text())
    by_name = {Path(p["file"]).name: p for p in manifest["parts"]}
    have = {f.name: f for f in files}
    missing = [n for n in by_name if n not in have]
    if missing:
        raise SystemExit(f"missing parts: {missing}")
    for name, p in by_name.items():
        if _sha256(have[name]) != p["sha256"]:
            raise SystemExit(f"{have[name]}: checksum differs from the manifest (a broken copy)")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    class Joined(io.RawIOBase):
        """The parts, in the manifest's order, read as one stream."""

        def __init__(self, paths):
            self.paths, self.f = list(paths), None

        def readable(self):
            return True

        def readinto(self, b):
            while True:
                if self.f is None:
                    if not self.paths:
                        return 0
                    self.f = open(self.paths.pop(0), "rb")
                n = self.f.readinto(b)
                if n:
                    return n
                self.f.close()
                self.f = None

    ordered = [have[Path(p["file"]).name] for p in manifest["parts"]]
    with lzma.open(io.BufferedReader(Joined(ordered)), "rb") as xz, tarfile.open(fileobj=xz, mode="r|") as tar:
        for member in tar:
            name = Path(member.name).name  # flat: no paths from the archive
            if not member.isfile() or not name.endswith(".whl"):
                continue
            with tar.extractfile(member) as src, open(out_dir / name, "wb") as dst:
                shutil.copyfileobj(src, dst)
    wheels = sorted(out_dir.glob("*.whl"))
    absent = sorted(set(manifest["wheels"]) - {w.name for w in wheels})
    if absent:
        raise SystemExit(f"wheels missing after unpacking: {absent}")
    return wheels


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("pack")
    p.add_argument("wheel_dir")
    p.add_argument("out_dir")
    p.add_argument("--part-mib", type=float, default=55.0)
    p.add_argument("--preset", type=int, default=6, help="xz preset (0-9)")
    u = sub.add_parser("unpack")
    u.add_argument("out_dir")
    u.add_argument("parts", nargs="+")
    args = parser.parse_args(argv)
    if args.cmd == "pack":
        m = pack(Path(args.wheel_dir), Path(args.out_dir), args.part_mib, args.preset)
        total = sum(p["bytes"] for p in m["parts"])
        print(f"{len(m['wheels'])} wheels in {len(m['parts'])} parts, {total / MIB:.1f} MiB", file=sys.stderr)
    else:
        wheels = unpack(Path(args.out_dir), args.parts)
        print(f"{len(wheels)} wheels in {args.out_dir}", file=sys.stderr)


if __name__ == "__main__":
    main()
