"""Fuzz the ``npr`` command line: random and mutated bytes for every reader, random YAML for
styles, random flag values.

    make fuzz                                         # 10,000 cases, seed 0
    .venv/bin/python tests/fuzz/run_fuzz.py --seed 7 --cases 50000
    .venv/bin/python tests/fuzz/run_fuzz.py --seed 7 --case 1234     # one case again, verbosely

Every case runs the CLI in process (click's runner on ``nprcli.cli.main``), under an
address-space limit (``--memory``, 3 GiB by default). A case passes when it ends in exit 0, or
in exit 2 with one ``npr: error:`` line (or a click usage error). It fails on anything else:
an internal error (exit 70), a traceback, a warning (a second line on stderr), an exception
escaping the command, a hang (more than ``--timeout`` seconds), and, for a run that did not
succeed, any change to the output files that were there before (pre-created with known bytes)
or any file left beside them. Inputs of failing cases are kept in ``--keep`` with the command
that reproduces them. Case ``i`` of seed ``s`` is the same on every run.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import signal
import struct
import sys
import tempfile
import time
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PRECIOUS = b"precious: an output from before this run\n"
STAGE_LINE = re.compile(r"^npr: [a-z_0-9]+ [0-9.]+ s$")   # a -v stage line: "npr: load 0.001 s"
MESH_EXTS = (".obj", ".off", ".ply", ".stl", ".glb", ".gltf")
INTERESTING_NUMBERS = ("0", "-0", "1", "-1", "2", "3", "7", "255", "256", "65535", "65536", "2147483647",
                       "-2147483648", "4294967295", "4294967296", "9999999999999", "1e308", "-1e308", "1e-320",
                       "nan", "inf", "-inf", "0.5", "1e-9", "1e9", "3.0e+38", "00", "+1", "0x10", "1_0", "")
INTERESTING_INTS = (0, 1, 2, 3, 0x7F, 0x80, 0xFF, 0x100, 0x7FFF, 0x8000, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000,
                    0xFFFFFFFF, 1000000, 100000000)


class Hang(BaseException):
    """A case ran longer than its time limit (BaseException: nothing in npr catches it)."""


# ---------------------------------------------------------------------------------- corpus

def _cube_obj() -> bytes:
    return (b"# cube\nmtllib cube.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
            b"v 1 1 1\nv 0 1 1\nvt 0 0\nvn 0 0 1\ng sides\nusemtl red\nf 1/1/1 4/1/1 3/1/1 2/1/1\n"
            b"f 5//1 6//1 7//1 8//1\nf 1 2 6 5\nf -7 -6 -2 -3\nf 3 4 8 7\nf 4 1 5 8\n")


def _ply_strips(binary: bool) -> bytes:
    verts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (2, 0, 0), (2, 1, 0.5)]
    strip = [0, 1, 2, 3, -1, 1, 4, 3, 5]
    head = ("ply\nformat {} 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
            "element tristrips 1\nproperty list int int vertex_indices\nend_header\n")
    if binary:
        return (head.format("binary_little_endian").encode() + b"".join(struct.pack("<3f", *v) for v in verts)
                + struct.pack("<i", len(strip)) + struct.pack(f"<{len(strip)}i", *strip))
    body = "".join(f"{x} {y} {z}\n" for x, y, z in verts) + " ".join(map(str, [len(strip), *strip])) + "\n"
    return head.format("ascii").encode() + body.encode()


def _png(width: int, height: int) -> bytes:
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    rows = b"".join(b"\0" + bytes((255 if (x // 4 + y // 4) % 2 else 0) for x in range(width)) for y in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def build_corpus() -> dict[str, list[bytes]]:
    """Valid seed inputs per kind: mesh extensions, "yaml", "png", "json" (camera paths), "csv"."""
    import trimesh
    from trimesh.exchange.gltf import export_gltf

    ball = trimesh.creation.icosphere(1)
    box = trimesh.creation.box()
    scene = trimesh.Scene([ball, box.apply_translation([2, 0, 0])])
    corpus: dict[str, list[bytes]] = {
        ".obj": [_cube_obj(), ball.export(file_type="obj").encode()],
        ".off": [ball.export(file_type="off").encode(),
                 b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n4 0 1 3 2\n"],
        ".ply": [ball.export(file_type="ply", encoding="ascii"), ball.export(file_type="ply", encoding="binary"),
                 _ply_strips(False), _ply_strips(True)],
        ".stl": [ball.export(file_type="stl"), ball.export(file_type="stl_ascii").encode()],
        ".glb": [scene.export(file_type="glb")],
        ".gltf": [export_gltf(ball, embed_buffers=True)["model.gltf"]],
    }
    styles = REPO / "styles"
    corpus["yaml"] = [p.read_bytes() for p in sorted(styles.glob("*.yaml"))]
    corpus["png"] = [_png(24, 16), _png(3, 40)]
    corpus["json"] = [json.dumps([{"eye": [3, 2, 4], "target": [0, 0, 0]},
                                  {"eye": [0, 1, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40}]).encode()]
    corpus["csv"] = [b"knob,setting,error,error_unit,seconds,scene,length_ratio,rays\n"
                     b"simplify,1px (10 points),0.5,px_hausdorff,0.01,sphere,nan,0\n"
                     b"visibility,chop-1px,0.02,mislabelled_length_fraction,0.2,torus,1.01,120\n"]
    return corpus


# -------------------------------------------------------------------------------- mutation

def mutate(data: bytes, rng: random.Random, others: list[bytes]) -> bytes:
    """1-5 random edits: bit flips, random, inserted, deleted or repeated bytes, truncation,
    splices from another input, interesting numbers in text or as 4-byte integers."""
    b = bytearray(data)
    for _ in range(rng.randint(1, 5)):
        op = rng.randrange(10)
        n = len(b)
        at = rng.randrange(n + 1)
        if op == 0 and n:
            for _ in range(rng.randint(1, 8)):
                i = rng.randrange(n)
                b[i] ^= 1 << rng.randrange(8)
        elif op == 1 and n:
            b[at:at + rng.randint(1, 16)] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
        elif op == 2:
            b[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
        elif op == 3 and n:
            del b[at:at + rng.randint(1, max(1, n // 4))]
        elif op == 4 and n:
            chunk = b[at:at + rng.randint(1, 256)]
            b[at:at] = chunk * rng.randint(1, 20)
        elif op == 5 and n:
            del b[rng.randrange(n):]
        elif op == 6 and others:
            other = rng.choice(others)
            j = rng.randrange(len(other) + 1)
            b[at:] = other[j:j + rng.randint(1, 2048)]
        elif op == 7:
            _replace_number(b, rng)
        elif op == 8 and n >= 4:
            i = rng.randrange(n - 3)
            b[i:i + 4] = struct.pack("<I", rng.choice(INTERESTING_INTS))
        elif op == 9:
            b[at:at] = rng.choice((b"\\\n", b"\r\n", b"\0", b"\xff\xfe", b"-1", b" -1 ", b"\n", b"\t", b"#"))
    return bytes(b)


def _replace_number(b: bytearray, rng: random.Random) -> None:
    digits = [i for i in range(len(b)) if 48 <= b[i] <= 57]
    if not digits:
        return
    i = rng.choice(digits)
    j = i
    while j < len(b) and (48 <= b[j] <= 57 or b[j] in b".eE-+"):
        j += 1
    while i > 0 and (48 <= b[i - 1] <= 57 or b[i - 1] in b".-"):
        i -= 1
    b[i:j] = rng.choice(INTERESTING_NUMBERS).encode()


def random_bytes(rng: random.Random) -> bytes:
    n = rng.choice((0, 1, 4, 84, rng.randrange(2000)))
    if rng.random() < 0.5:
        return bytes(rng.randrange(256) for _ in range(n))
    return bytes(rng.choice(b" \n0123456789.-+efvnotsplyOFFsolid/#\\") for _ in range(n))


# ---------------------------------------------------------------------------- random YAML

def random_value(rng: random.Random, depth: int = 0):
    kind = rng.randrange(12 if depth < 4 else 8)
    if kind == 0:
        return rng.choice((0, 1, -1, 2, 7, 255, 10 ** 6, 2 ** 31, -(2 ** 63), 10 ** 30))
    if kind == 1:
        return rng.choice((0.0, 0.5, -0.5, 1e-12, 1e12, 1e308, -1e308, 5e-324, 0.25, 179.999, 1000.0))
    if kind == 2:
        return rng.choice((True, False, None))
    if kind in (3, 4):
        return rng.choice(("", "black", "#abc", "#GGGGGG", "red", "round", "butt", "square", "taper",
                           "linear", "custom", "visible", "hidden", "all", "contour", "crease", "boundary",
                           "silhouette", "toon", "stipple", "hatch", "engrave", "sketch", "pencil", "brush",
                           "charcoal", "felt", "turning", "product", "max", "nearest", "x" * rng.randrange(300),
                           "nan", ".inf", "1e3", "2001-12-14", "~", "yes", "no", "0x1F", "0o17", "1_000"))
    if kind == 5:
        return [random_value(rng, depth + 1) for _ in range(rng.randrange(4))]
    if kind == 6:
        return [rng.choice((0.0, 0.5, 1.0, 2.0)), rng.choice((0.0, 1.0, -1.0, 0.5))]
    if kind == 7:
        return rng.choice((0, 1, 2, 3, 4, 5)) * 0.25
    return {rng.choice(STYLE_KEYS): random_value(rng, depth + 1) for _ in range(rng.randrange(1, 5))}


STYLE_KEYS: tuple = ()


def _style_keys() -> tuple:
    """Every field name of the style dataclasses (so random mappings hit real keys)."""
    from dataclasses import fields, is_dataclass

    from nprcli.style import schema
    names = set()
    for obj in vars(schema).values():
        if isinstance(obj, type) and is_dataclass(obj):
            names.update(f.name for f in fields(obj))
    return tuple(sorted(names))


def schema_style(rng: random.Random) -> dict:
    """A style that mostly validates: some fields of every section, each at a bound of its range,
    just inside it, mid-range or (without a bound) very large, now and then just outside."""
    from nprcli.style.schema import Style
    return _schema_object(Style, rng, 0)


def _schema_object(cls, rng: random.Random, depth: int) -> dict:
    from dataclasses import fields

    from nprcli.style.schema import spec_of
    chance = 0.5 if depth == 0 else 0.3
    return {f.name: _schema_value(spec_of(f), rng, depth) for f in fields(cls) if rng.random() < chance}


def _schema_value(spec, rng: random.Random, depth: int):
    if spec.nullable and rng.random() < 0.1:
        return None
    kind = spec.kind
    if kind in ("int", "float"):
        return _schema_number(spec, rng)
    if kind == "bool":
        return rng.random() < 0.5
    if kind == "enum":
        return rng.choice(spec.choices)
    if kind == "color":
        return rng.choice(("#abc", "black", "#123456", "white", "grey"))
    if kind == "str":
        return rng.choice(("", "x", "*", "0", "1", "a" * 80))
    if kind == "object":
        return _schema_object(spec.cls, rng, depth + 1) if depth < 4 else {}
    if isinstance(spec.items, tuple):
        return [_schema_value(s, rng, depth + 1) for s in spec.items]
    n = rng.choice((spec.min_items, spec.min_items, spec.min_items + 1, 3))
    return [_schema_value(spec.items, rng, depth + 1) for _ in range(n)]


def _schema_number(spec, rng: random.Random):
    lo = spec.min if spec.min is not None else spec.gt
    hi = spec.max
    picks = [lo if spec.min is not None else None, hi, 0.5, 1.0, 2.0]
    if spec.gt is not None:
        picks += [spec.gt + 1e-9, spec.gt + 1e-3]
    if lo is not None and hi is not None:
        picks += [rng.uniform(lo, hi), (lo + hi) / 2]
    if hi is None:
        picks += [100.0, 1e4, 1e6, 1e12, 1e300]
    if lo is None:
        picks += [-1.0, -1e6, -1e300]
    if rng.random() < 0.03:   # just outside the range
        picks = [v for v in (None if lo is None else lo - 1e-9, None if hi is None else hi + 1e-9) if v is not None]
    value = rng.choice([v for v in picks if v is not None] or [0.0])
    if spec.kind == "int":
        return int(max(min(value, 2 ** 62), -(2 ** 62))) if value == value else 0
    return float(value)


def random_style(rng: random.Random, corpus: dict) -> bytes:
    """A style: a bundled one mutated, one from the schema with values at and beyond the bounds
    of each range, one made of schema keys and random values, or YAML with anchors, tags and
    nesting."""
    import yaml
    pick = rng.randrange(6)
    if pick >= 4:
        return yaml.safe_dump(schema_style(rng), sort_keys=False).encode()
    if pick == 0:
        return mutate(rng.choice(corpus["yaml"]), rng, corpus["yaml"])
    if pick == 1:
        doc = yaml.safe_load(rng.choice(corpus["yaml"])) or {}
        for _ in range(rng.randint(1, 4)):
            _poke(doc, rng)
        return yaml.safe_dump(doc, sort_keys=False).encode()
    if pick == 2:
        data = {rng.choice(("page", "features", "line_sets", "fills", "plotter", "seed", "name", "description")):
                random_value(rng) for _ in range(rng.randrange(1, 5))}
        if rng.random() < 0.6:
            data["line_sets"] = [random_value(rng, 1) if rng.random() < 0.3 else
                                 {rng.choice(STYLE_KEYS): random_value(rng, 2) for _ in range(rng.randrange(4))}
                                 for _ in range(rng.randrange(1, 3))]
        return yaml.safe_dump(data, sort_keys=False).encode()
    tricks = ("a: &a [1, 2]\nb: *a\n", "x: !!python/object:os.system ls\n", "x: !!binary '@@'\n",
              "<<: {name: q}\n", "name: [" * rng.randrange(1, 200) + "]" * rng.randrange(200),
              "? [a, b]\n: c\n", "line_sets: *undefined\n", "%YAML 1.1\n---\nname: x\n---\nname: y\n",
              "name: !!timestamp 2001-99-99\n", "seed: !!int " + "9" * rng.randrange(1, 6000) + "\n",
              "{" * 70 + "}" * 70, "page: {size: [" + ", ".join(str(rng.choice((1, 0, -5, 99999, 2**40)))
                                                               for _ in range(2)) + "]}\n")
    return rng.choice(tricks).encode()


def _poke(doc, rng: random.Random) -> None:
    """Replace a random value somewhere inside ``doc`` (a loaded style) by a random one."""
    node = doc
    for _ in range(8):
        if isinstance(node, dict) and node:
            key = rng.choice(list(node))
        elif isinstance(node, list) and node:
            key = rng.randrange(len(node))
        else:
            if isinstance(node, dict):
                node[rng.choice(STYLE_KEYS)] = random_value(rng, 2)
            return
        child = node[key]
        if isinstance(child, (dict, list)) and rng.random() < 0.7:
            node = child
            continue
        node[key] = random_value(rng, 2)
        return


# ---------------------------------------------------------------------------- random flags

def random_flags(rng: random.Random, command) -> list[str]:
    """Random values for a random subset of a click command's options (from its parameters,
    so new flags are fuzzed too); -o, --camera-path, --stats and --style are set elsewhere."""
    import click
    skip = {"outputs", "camera_path", "stats_dest", "style"}
    opts = [p for p in command.params if isinstance(p, click.Option) and p.name not in skip]
    args: list[str] = []
    for p in rng.sample(opts, k=min(len(opts), rng.randint(1, 5))):
        flag = rng.choice([o for o in p.opts if o.startswith("--")] or p.opts)
        if p.is_flag:
            args.append(flag)
            continue
        args += [flag, _flag_value(p, rng)]
    if rng.random() < 0.05:
        args.append(rng.choice(("--no-such-flag", "--siz", "-x", "--size")))
    return args


def _flag_value(p, rng: random.Random) -> str:
    import click
    t = p.type
    garbage = ("", "x", "nan", "inf", "-1", "1e400", "0", ",", "1,2,3,4,5", "\0", "a" * 300)
    if rng.random() < 0.15:
        return rng.choice(garbage)
    if p.name == "frames":
        return str(rng.choice((1, 2, 3)))
    if p.name == "size":
        w, h = (rng.choice((1, 2, 16, 48, 64, 100)) for _ in range(2))
        if rng.random() < 0.05:
            w, h = rng.choice(((32768, 32768), (20000, 100), (1, 32768), (0, 10), (40000, 40000), (6000, 6000)))
        return f"{w}x{h}"
    if isinstance(t, click.Choice):
        return rng.choice(list(t.choices))
    if isinstance(t, (click.FloatRange, click.IntRange)):
        lo = t.min if t.min is not None else -1e6
        hi = t.max if t.max is not None else 1e6
        pick = rng.choice((lo, hi, (lo + hi) / 2, lo + 1e-9, rng.uniform(lo, min(hi, lo + 100))))
        return str(int(pick)) if isinstance(t, click.IntRange) else repr(float(pick))
    if p.name in ("view", "eye", "target", "up"):
        n = 2 if p.name == "view" else 3
        vals = [rng.choice((0, 1, -1, 0.5, 90, 1e-12, 1e12, 3, 1e300)) for _ in range(n)]
        return ",".join(repr(float(v)) for v in vals)
    if p.name == "lines":
        from nprcli.lines.types import LINE_TYPES
        return ",".join(rng.sample(list(LINE_TYPES), k=rng.randint(1, 3)))
    if p.name == "sections":
        return ",".join(repr(rng.choice((0.0, 0.5, 1.0, -1.0, 1e-12))) for _ in range(6))
    if p.name == "paper":
        return rng.choice(("a4", "a3", "letter", "300x200mm", "1x1mm", "0x0mm", "100000x100000mm", "b9"))
    return rng.choice(garbage)


# ------------------------------------------------------------------------------------ cases

@dataclass
class Case:
    index: int
    kind: str
    args: list[str]
    files: dict[str, bytes] = field(default_factory=dict)   # name -> bytes, written into the case folder
    outputs: list[str] = field(default_factory=list)         # pre-created with PRECIOUS
    env: dict = field(default_factory=dict)


def make_case(seed: int, index: int, corpus: dict, main) -> Case:
    rng = random.Random(seed * 1_000_003 + index)
    roll = rng.random()
    outs3 = ["out.svg", "out.png", "out.json"]
    size = ["--size", rng.choice(("48x48", "32x64", "64x40"))]
    if roll < 0.45:   # a reader
        ext = rng.choice(MESH_EXTS)
        data = random_bytes(rng) if rng.random() < 0.1 else mutate(rng.choice(corpus[ext]), rng,
                                                                    [d for v in corpus.values() for d in v])
        name = f"m{index}{ext}"
        if rng.random() < 0.75:
            return Case(index, f"read{ext}", ["info", name], {name: data})
        return Case(index, f"render{ext}", ["render", name, *sum((["-o", o] for o in outs3), []), *size],
                    {name: data}, outs3)
    if roll < 0.70:   # a style
        name = f"s{index}.yaml"
        data = random_style(rng, corpus)
        if rng.random() < 0.5:
            return Case(index, "style-check", ["style", "check", name], {name: data})
        return Case(index, "style-render", ["render", "cube.obj", "--style", name, "-o", "out.svg", "-o", "out.png",
                                            *size], {name: data}, ["out.svg", "out.png"])
    if roll < 0.92:   # flags
        model = rng.choice(("cube.obj", "ball.obj"))
        outs = rng.sample(outs3, k=rng.randint(1, 3))
        flags = random_flags(rng, main.commands["render"])
        if "--size" not in flags and "--page" not in flags:
            flags += size
        if rng.random() < 0.2:
            flags += ["--style", rng.choice(("pencil", "toon", "stipple", "hatch", "plotter", "sketchy", "brush",
                                             "engrave", "comic", "technical", "nosuchstyle"))]
        if rng.random() < 0.1:
            flags += ["--stats", "stats.json"]
            outs = outs + ["stats.json"]
        frames = [o.replace(".", "-0000.") for o in outs] + [o.replace(".", "-0001.") for o in outs]
        return Case(index, "flags", ["render", model, *sum((["-o", o] for o in outs if o != "stats.json"), []),
                                     *flags], {}, outs + frames)
    if roll < 0.96:   # camera path
        name = f"p{index}.json"
        keys = ("eye", "target", "up", "fov", "fovy")
        data = mutate(corpus["json"][0], rng, corpus["json"]) if rng.random() < 0.6 else json.dumps(
            [random_value(rng, 1) if rng.random() < 0.2 else
             {rng.choice(keys): random_value(rng, 3) for _ in range(rng.randint(1, 4))}
             for _ in range(rng.randint(0, 3))]).encode()
        outs = ["out.svg", "out-0000.svg", "out-0001.svg", "out-0002.svg"]
        return Case(index, "camera-path", ["render", "cube.obj", "-o", "out.svg", "--camera-path", name, *size],
                    {name: data}, outs)
    if roll < 0.985:  # npr edges
        name = f"i{index}.png"
        data = mutate(rng.choice(corpus["png"]), rng, corpus["png"])
        extra = rng.choice(([], ["--threshold", "0.001"], ["--sigma", "0"], ["--sigma", "1e6"], ["--min-points", "2"]))
        return Case(index, "edges", ["edges", name, "-o", "out.png", "-o", "out.svg", *extra], {name: data},
                    ["out.png", "out.svg"])
    name = f"c{index}.csv"
    data = mutate(corpus["csv"][0], rng, corpus["csv"]) if rng.random() < 0.8 else random_bytes(rng)
    return Case(index, "bench-csv", ["bench", "accuracy", "--from-csv", name, "--out-dir", "."], {name: data},
                ["accuracy.csv", "accuracy.png"])


# -------------------------------------------------------------------------------- running

@dataclass
class Outcome:
    ok: bool
    why: str = ""
    exit_code: int | None = None
    stderr: str = ""
    warned: str = ""      # the first warning's category, place and message
    seconds: float = 0.0


def run_case(case: Case, folder: Path, runner, main, timeout: float) -> Outcome:
    """Write the case's files and outputs into ``folder`` (the working directory), run it and
    judge the result."""
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
    for name in case.outputs:
        (folder / name).write_bytes(PRECIOUS)
    before = {p.name for p in folder.iterdir()}

    def on_alarm(signum, frame):
        raise Hang()

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = runner.invoke(main, case.args, env=case.env or None, catch_exceptions=True)
    except Hang:
        return Outcome(False, f"hang: still running after {timeout:g} s", seconds=time.perf_counter() - t0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    first = caught[0] if caught else None
    warned = "" if first is None else \
        f"{first.category.__name__} at {Path(first.filename).name}:{first.lineno}: {first.message}"
    out = Outcome(True, exit_code=res.exit_code, stderr=res.stderr, warned=warned[:200],
                  seconds=time.perf_counter() - t0)
    err_lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    if "-v" in case.args or "--verbose" in case.args:   # its stage lines come before any error
        err_lines = [ln for ln in err_lines if not STAGE_LINE.match(ln)]
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        out.ok, out.why = False, f"exception escaped: {type(res.exception).__name__}: {res.exception}"
    elif "Traceback" in res.stderr or "Traceback" in res.stdout:
        out.ok, out.why = False, "traceback printed"
    elif warned:
        out.ok, out.why = False, f"a warning went to stderr: {warned}"
    elif res.exit_code == 0:
        pass
    elif res.exit_code == 2 and len(err_lines) == 1 and err_lines[0].startswith("npr: error: "):
        pass
    elif res.exit_code == 2 and any(ln.startswith(("Usage:", "Error:", "Try ")) for ln in err_lines):
        pass   # click's usage error
    else:
        out.ok = False
        out.why = f"exit {res.exit_code}: " + (" | ".join(err_lines)[:300] or "(nothing on stderr)")
    if res.exit_code != 0 and out.ok:
        changed = [n for n in case.outputs if (folder / n).read_bytes() != PRECIOUS]
        stray = sorted({p.name for p in folder.iterdir()} - before)
        if changed or stray:
            out.ok, out.why = False, f"failed run changed outputs {changed} or left files {stray}"
    return out


def _clean(folder: Path) -> None:
    for p in folder.iterdir():
        if p.name not in ("cube.obj", "ball.obj"):
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()


def _keep(case: Case, keep: Path, outcome: Outcome, work: Path) -> str:
    """Save a failing case's inputs; the command that reproduces it."""
    where = keep / f"case-{case.index}"
    where.mkdir(parents=True, exist_ok=True)
    for name, data in case.files.items():
        (where / name).write_bytes(data)
    for model in ("cube.obj", "ball.obj"):
        if model in case.args:
            shutil.copy(work / model, where)
    cmd = "cd " + str(where) + " && npr " + " ".join(_quote(a) for a in case.args)
    (where / "README").write_text(f"{outcome.why}\n{cmd}\n")
    return cmd


def _quote(a: str) -> str:
    return a if a and all(c.isalnum() or c in "-_./,:=+" for c in a) else repr(a)


def _limit_memory(gib: float) -> None:
    try:
        import resource
        limit = int(gib * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError) as exc:
        print(f"fuzz: cannot limit memory ({exc})", file=sys.stderr)


def main_fuzz(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--case", type=int, default=None, help="run only this case and show its output")
    ap.add_argument("--timeout", type=float, default=150.0, help="seconds a case may run")
    ap.add_argument("--memory", type=float, default=3.0, help="address-space limit in GiB (0: none)")
    ap.add_argument("--keep", default=None, help="folder for failing inputs (default: a new temporary one)")
    opts = ap.parse_args(argv)
    if opts.memory > 0:
        _limit_memory(opts.memory)
    from click.testing import CliRunner

    from nprcli.cli import main
    global STYLE_KEYS
    STYLE_KEYS = _style_keys()
    corpus = build_corpus()
    root = Path(tempfile.mkdtemp(prefix="npr-fuzz-"))
    work = root / "work"
    work.mkdir()
    (work / "cube.obj").write_bytes(_cube_obj())
    (work / "ball.obj").write_bytes(corpus[".obj"][1])
    keep = Path(opts.keep) if opts.keep else root / "failures"
    runner = CliRunner()
    indices = [opts.case] if opts.case is not None else range(opts.cases)
    old_cwd = os.getcwd()
    os.chdir(work)
    failures, warned, kinds, slow = [], {}, {}, (0.0, None)
    t0 = time.perf_counter()
    try:
        for n, i in enumerate(indices):
            case = make_case(opts.seed, i, corpus, main)
            outcome = run_case(case, work, runner, main, opts.timeout)
            kinds[case.kind] = kinds.get(case.kind, 0) + 1
            if outcome.warned:
                warned.setdefault(outcome.warned, []).append(i)
            if outcome.seconds > slow[0]:
                slow = (outcome.seconds, i)
            if opts.case is not None:
                print(f"case {i} ({case.kind}): npr {' '.join(_quote(a) for a in case.args)}")
                print(f"exit {outcome.exit_code}, {outcome.seconds:.2f} s\n{outcome.stderr}")
            if not outcome.ok:
                cmd = _keep(case, keep, outcome, work)
                failures.append((i, outcome.why, cmd))
                print(f"FAIL case {i} ({case.kind}): {outcome.why}\n  reproduce: {cmd}", flush=True)
            _clean(work)
            if (n + 1) % 1000 == 0:
                print(f"{n + 1} cases, {len(failures)} failures, {time.perf_counter() - t0:.0f} s", flush=True)
    finally:
        os.chdir(old_cwd)
    total = len(indices)
    print(f"fuzz seed {opts.seed}: {total} cases in {time.perf_counter() - t0:.0f} s "
          f"({', '.join(f'{k} {v}' for k, v in sorted(kinds.items()))}); {len(failures)} failures; "
          f"{sum(map(len, warned.values()))} cases printed warnings; slowest case {slow[1]} ({slow[0]:.1f} s)")
    for text, where in sorted(warned.items(), key=lambda kv: -len(kv[1])):
        print(f"  warning in {len(where)} cases (e.g. case {where[0]}): {text}")
    if failures:
        print(f"failing inputs kept in {keep}")
    shutil.rmtree(work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main_fuzz())
