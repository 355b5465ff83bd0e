"""Big general scenes for `make bench`, written once to a cache folder and reused.

Every scene is centred on its bounding box and scaled to unit radius (largest vertex distance
from the centre = 1), in the files' own Y-up coordinates: the normalisation Blender's Line Art
script (../shared/anchors/line_art.py) applies on import is then the identity, so npr and Line
Art see the same model from the same camera (see :func:`line_art_camera`).

- ``bunnies36``: 36 Stanford bunnies, each rotated and scaled differently, in a 4 x 3 x 3
  block, merged into one object (2.5M faces), as binary PLY and as OBJ;
- ``fertility4``: one connected mesh, fertility loop-subdivided four times (2.3M faces);
- ``assembly``: a CAD-like assembly of 420 parts (fandisk and wingnut copies, boxes,
  cylinders, cones, tori, capsules, spheres of their own sizes), each transformed differently,
  each its own node of a GLB (1.3M faces); Line Art reads the same triangles merged into one
  OBJ object (its script normalises one object).

The folder is $NPR_BENCH_CACHE, else <tmp>/npr-bench-scenes; a file is rebuilt when missing
(its version, in its name, is bumped when its recipe changes).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

VERSIONS = {"bunnies36": 2, "fertility4": 1, "assembly": 2}  # in the file names: bump one to rebuild it


def cache_dir() -> Path:
    d = Path(os.environ.get("NPR_BENCH_CACHE") or Path(tempfile.gettempdir()) / "npr-bench-scenes")
    d.mkdir(parents=True, exist_ok=True)
    return d


def line_art_camera(yaw: float = 35.0, pitch: float = 20.0, dist: float = 3.2) -> list[str]:
    """npr camera options for line_art.py's default view of a unit-radius model: its camera,
    given in Blender's Z-up frame (x, y, z) = (x, -z, y) of the file's coordinates, mapped back
    to the file's Y-up frame; 50 mm lens on a 36 mm sensor (fov 39.5978 degrees)."""
    y, p = math.radians(yaw), math.radians(pitch)
    bx, by, bz = dist * math.cos(p) * math.sin(y), -dist * math.cos(p) * math.cos(y), dist * math.sin(p)
    eye = (bx, bz, -by)  # file coordinates: x = X, y = Z, z = -Y
    return ["--eye", ",".join(f"{c:.6f}" for c in eye), "--target", "0,0,0", "--up", "0,1,0",
            "--fov", "39.5978", "--size", "1024x1024"]


def _normalise(v: np.ndarray) -> np.ndarray:
    c = 0.5 * (v.min(axis=0) + v.max(axis=0))
    v = v - c
    return v / np.sqrt((v * v).sum(axis=1)).max()


def _rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """n uniformly random rotation matrices (from unit quaternions)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """A one-object OBJ, written with numpy's string formatting (2.5M faces in ~15 s)."""
    tmp = path.with_suffix(path.suffix + ".part")
    with open(tmp, "w") as fh:
        fh.write("o scene\n")
        fh.write("\n".join("v " + " ".join(r) for r in np.char.mod("%.6f", vertices).tolist()) + "\n")
        fh.write("\n".join("f %d %d %d" % tuple(r) for r in (faces + 1).tolist()) + "\n")
    tmp.replace(path)


def _write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    tmp = path.with_suffix(".part")
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    rec = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    rec["n"], rec["v"] = 3, faces
    with open(tmp, "wb") as fh:
        fh.write(header.encode())
        fh.write(vertices.astype("<f4").tobytes())
        fh.write(rec.tobytes())
    tmp.replace(path)


def _load(models: Path, name: str):
    from nprcli.mesh.load import load_objects
    obj = load_objects(models / name)[0]
    return np.asarray(obj.vertices, np.float64), np.asarray(obj.faces, np.int64)


def bunnies36(models: Path, dest: Path) -> None:
    """36 bunnies, each rotated (uniformly at random) and scaled (0.6 to 1.4) differently, in a
    4 x 3 x 3 block, 2.9 bounding-sphere radii apart (they do not touch), merged into one mesh."""
    v, f = _load(models, "stanford-bunny.obj")
    v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
    radius = np.sqrt((v * v).sum(axis=1)).max()
    rng = np.random.default_rng(36)
    rot = _rotations(36, rng)
    scale = rng.uniform(0.6, 1.4, 36)
    vs, fs = [], []
    for i in range(36):
        offset = 2.9 * radius * np.array([i % 4, (i // 4) % 3, i // 12], np.float64)
        vs.append(scale[i] * v @ rot[i].T + offset)
        fs.append(f + i * len(v))
    verts, faces = _normalise(np.concatenate(vs)), np.concatenate(fs)
    if dest.suffix == ".ply":
        _write_ply(dest, verts, faces)
    else:
        write_obj(dest, verts, faces)


def fertility4(models: Path, dest: Path) -> None:
    """fertility (9k faces, closed, genus 4) loop-subdivided four times: 2.3M faces."""
    import trimesh
    v, f = _load(models, "fertility.obj")
    v, f = trimesh.remesh.subdivide_loop(v, f, iterations=4)
    write_obj(dest, _normalise(np.asarray(v)), np.asarray(f))


def _assembly_parts(models: Path):
    """(name, vertices, faces, rotation, centre) of every part: on a 9 x 6 x 9 grid of unit
    cells with a little jitter, each part 0.3 to 0.5 cells in radius, so that neighbours touch
    or pass into each other now and then, as the parts of a machine do."""
    import trimesh
    rng = np.random.default_rng(420)
    fan = _load(models, "fandisk.obj")
    nut = _load(models, "wingnut.obj")
    shapes = []
    for k in range(60):
        shapes.append((f"fandisk{k}", *fan))
        shapes.append((f"wingnut{k}", *nut))
    makers = {
        "box": lambda: trimesh.creation.box(extents=rng.uniform(0.2, 1.0, 3)),
        "cylinder": lambda: trimesh.creation.cylinder(radius=rng.uniform(0.05, 0.4), height=rng.uniform(0.3, 1.2),
                                                      sections=int(rng.integers(24, 96))),
        "cone": lambda: trimesh.creation.cone(radius=rng.uniform(0.1, 0.4), height=rng.uniform(0.3, 1.0),
                                              sections=int(rng.integers(24, 96))),
        "torus": lambda: trimesh.creation.torus(major_radius=rng.uniform(0.2, 0.45),
                                                minor_radius=rng.uniform(0.03, 0.12),
                                                major_sections=int(rng.integers(32, 96)),
                                                minor_sections=int(rng.integers(12, 32))),
        "capsule": lambda: trimesh.creation.capsule(height=rng.uniform(0.2, 0.8), radius=rng.uniform(0.05, 0.25),
                                                    count=[int(rng.integers(16, 48))] * 2),
        "sphere": lambda: trimesh.creation.icosphere(subdivisions=int(rng.integers(2, 4)),
                                                     radius=rng.uniform(0.1, 0.4)),
    }
    for k in range(300):
        kind = list(makers)[k % len(makers)]
        m = makers[kind]()
        shapes.append((f"{kind}{k}", np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)))
    order = rng.permutation(len(shapes))
    cells = [(i, j, k) for i in range(9) for j in range(6) for k in range(9)]
    rot = _rotations(len(shapes), rng)
    parts = []
    for slot, s in enumerate(order):
        name, v, f = shapes[s]
        v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
        size = np.sqrt((v * v).sum(axis=1)).max()
        scale = rng.uniform(0.3, 0.5) / size
        centre = np.array(cells[slot], np.float64) + rng.uniform(-0.1, 0.1, 3)
        parts.append((name, scale * v, f, rot[slot], centre))
    return parts


def assembly(models: Path, dest_glb: Path, dest_obj: Path) -> None:
    """The parts as nodes of a GLB, each its geometry in its own frame and its placement in the
    node's transform (as CAD exports have it), and the same triangles as one OBJ object."""
    import trimesh
    parts = _assembly_parts(models)
    placed = [v @ R.T + t for _, v, _, R, t in parts]
    allv = np.concatenate(placed)
    c = 0.5 * (allv.min(axis=0) + allv.max(axis=0))
    r = np.sqrt(((allv - c) ** 2).sum(axis=1)).max()
    scene = trimesh.Scene()
    for name, v, f, R, t in parts:
        T = np.eye(4)
        T[:3, :3] = R / r
        T[:3, 3] = (t - c) / r
        scene.add_geometry(trimesh.Trimesh(v, f, process=False), node_name=name, geom_name=name, transform=T)
    tmp = dest_glb.with_suffix(".part")
    tmp.write_bytes(scene.export(file_type="glb"))
    tmp.replace(dest_glb)
    offsets = np.cumsum([0] + [len(v) for v in placed])
    write_obj(dest_obj, (allv - c) / r, np.concatenate([p[2] + o for p, o in zip(parts, offsets)]))


def build(models: Path) -> dict[str, Path]:
    """Every scene file, built when missing: {"bunnies36.ply": path, ...}."""
    d = cache_dir()
    names = ("bunnies36.ply", "bunnies36.obj", "fertility4.obj", "assembly.glb", "assembly.obj")
    paths = {n: d / f"v{VERSIONS[n.split('.')[0]]}-{n}" for n in names}
    for n in ("bunnies36.ply", "bunnies36.obj"):
        if not paths[n].exists():
            print(f"(building {paths[n]})", flush=True)
            bunnies36(models, paths[n])
    if not paths["fertility4.obj"].exists():
        print(f"(building {paths['fertility4.obj']})", flush=True)
        fertility4(models, paths["fertility4.obj"])
    if not (paths["assembly.glb"].exists() and paths["assembly.obj"].exists()):
        print(f"(building {paths['assembly.glb']})", flush=True)
        assembly(models, paths["assembly.glb"], paths["assembly.obj"])
    return paths
