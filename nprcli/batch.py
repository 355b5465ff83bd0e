"""Batch rendering: many models, one style, one output folder.

The plan is made up front and checked before any work starts: inputs are expanded (files,
folders, globs), sorted and deduplicated; every input gets its output names from a template;
two inputs that would write the same file are a usage error.  Then each input is rendered by
:func:`render_one` -- a top-level function taking plain picklable arguments, so the same job
runs in-process (``--jobs 1``), in a spawn-based process pool, or on a Dask cluster.  One bad
model never stops the batch: its error is recorded and the rest render.
"""

from __future__ import annotations

import gc
import glob
import hashlib
import json
import os
import string
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from nprcli.errors import NprError
from nprcli.output.atomic import OutputSet, check_destination, write_atomic

MESH_EXTS = (".obj", ".off", ".ply", ".stl", ".glb", ".gltf")
NAME_FIELDS = ("stem", "ext", "style", "frame", "parent", "index")
DEFAULT_TEMPLATE = "{stem}-{style}"
# what the default name adds, first that works, to inputs that would otherwise write one file
KEEP_APART = (("the extension", "{stem}-{ext}-{style}"), ("the folder", "{parent}-{stem}-{style}"),
              ("the folder and the extension", "{parent}-{stem}-{ext}-{style}"),
              ("the index", "{stem}-{index}-{style}"))
SCHEDULER_SECONDS = 3.0     # a Dask scheduler must answer within this (then 5 s more to connect)
_GLOB_CHARS = set("*?[")

# exit codes
EXIT_OK = 0
EXIT_USAGE = 2
EXIT_FAILED = 3


# ------------------------------------------------------------------ inputs ---

def _is_mesh(path: str) -> bool:
    return Path(path).suffix.lower() in MESH_EXTS


def _walk(folder: str) -> list[str]:
    found = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        found += [os.path.join(root, f) for f in files if _is_mesh(f) and not f.startswith(".")]
    return found


def expand_inputs(patterns: Iterable[str]) -> list[str]:
    """Files, folders (recursively, mesh extensions only) and globs -> sorted, deduplicated paths.

    A file named explicitly is kept whatever its extension (the render then says what is wrong
    with it); files found in folders or by globs are kept only with a mesh extension.  A path
    that does not exist, or a glob that matches nothing, is a usage error.
    """
    found: list[str] = []
    for pat in patterns:
        if os.path.isdir(pat):
            found += _walk(pat)
        elif os.path.isfile(pat):
            found.append(pat)
        elif _GLOB_CHARS & set(pat):
            matches = glob.glob(pat, recursive=True)
            if not matches:
                raise NprError(f"{pat}: matches no files")
            for m in matches:
                if os.path.isdir(m):
                    found += _walk(m)
                elif os.path.isfile(m) and _is_mesh(m):
                    found.append(m)
        else:
            raise NprError(f"{pat}: no such file or folder")
    seen: dict[str, str] = {}
    for p in sorted(os.path.normpath(p) for p in found):
        seen.setdefault(os.path.realpath(p), p)
    out = sorted(seen.values())
    if not out:
        raise NprError(f"no mesh files ({', '.join(MESH_EXTS)}) in {', '.join(patterns)}")
    return out


# -------------------------------------------------------------------- plan ---

@dataclass(eq=False)
class Job:
    index: int                          # position in the full sorted input list (stable across shards)
    input: str
    outputs: list[tuple[str, str]]      # (path, format)
    added: str = ""                     # what the default name added to keep it apart ("the extension", ...)


def check_template(template: str) -> None:
    """A template's fields are plain names from NAME_FIELDS, each with an optional format spec:
    no attribute or index access, no conversion, no nested fields."""
    try:
        parsed = list(string.Formatter().parse(template))
    except ValueError as exc:
        raise NprError(f"name template: bad template '{template}' ({exc})") from None
    known = ", ".join("{%s}" % n for n in NAME_FIELDS)
    for _, f, spec, conversion in parsed:
        if f is None:
            continue
        if f == "" or f.isdigit():
            raise NprError(f"name template: positional field '{{{f}}}' in '{template}' (use {{stem}}, {{style}}, ...)")
        if not f.isidentifier() or conversion or "{" in (spec or ""):
            written = f + (f"!{conversion}" if conversion else "") + (f":{spec}" if spec else "")
            raise NprError(f"name template: field '{{{written}}}' in '{template}' is not a plain name with an "
                           f"optional format spec (known: {known})")
        if f not in NAME_FIELDS:
            raise NprError(f"name template: unknown field '{{{f}}}' in '{template}' (known: {known})")


def output_name(template: str, input_path: str, style_name: str, index: int, frame: int = 0) -> str:
    p = Path(input_path)
    fields = {"stem": p.stem, "ext": p.suffix.lstrip("."), "style": style_name, "frame": frame,
              "parent": Path(os.path.abspath(input_path)).parent.name, "index": index}
    try:
        return template.format(**fields)
    except (ValueError, KeyError, IndexError, AttributeError, TypeError) as exc:
        raise NprError(f"name template: cannot fill template '{template}' ({exc})") from None


def default_names(inputs: list[str], style_name: str) -> tuple[list[str], list[str]]:
    """Names under DEFAULT_TEMPLATE, where inputs that would share a name get the first of
    KEEP_APART that tells them apart (only those inputs). Returns the names and, per input,
    what was added ("" for nothing)."""
    names = [output_name(DEFAULT_TEMPLATE, inp, style_name, i) for i, inp in enumerate(inputs)]
    added = [""] * len(inputs)
    groups: dict[str, list[int]] = defaultdict(list)
    for i, name in enumerate(names):
        groups[os.path.normcase(name)].append(i)
    for members in (m for m in groups.values() if len(m) > 1):
        what, apart = _kept_apart(members, inputs, style_name)
        for i, name in zip(members, apart):
            names[i], added[i] = name, what
    return names, added


def _kept_apart(members: list[int], inputs: list[str], style_name: str) -> tuple[str, list[str]]:
    """The first of KEEP_APART that gives the inputs ``members`` distinct names, and the names."""
    for what, template in KEEP_APART:
        names = [output_name(template, inputs[i], style_name, i) for i in members]
        if len({os.path.normcase(n) for n in names}) == len(names):
            return what, names
    raise AssertionError("the index tells any inputs apart")


def plan(inputs: list[str], out_dir: str, template: str | None, style_name: str,
         formats: list[str]) -> list[Job]:
    """One Job per input, output names filled in; raises NprError on any name collision.
    ``template`` None: DEFAULT_TEMPLATE, made unique where inputs would collide
    (:func:`default_names`)."""
    if template is None:
        names, added = default_names(inputs, style_name)
        template = DEFAULT_TEMPLATE
    else:
        check_template(template)
        names = [output_name(template, inp, style_name, i) for i, inp in enumerate(inputs)]
        added = [""] * len(inputs)
    root = os.path.normcase(os.path.abspath(out_dir))
    owner: dict[str, str] = {}
    jobs = []
    for i, inp in enumerate(inputs):
        name = names[i]
        if not name or os.path.isabs(name) or name.startswith(("/", "\\")):
            raise NprError(f"name template: '{name}' (from {inp}) must be a relative file name")
        outs = []
        for fmt in formats:
            path = os.path.join(out_dir, f"{name}.{fmt}")
            key = os.path.normcase(os.path.abspath(path))
            if os.path.commonpath([root, key]) != root:
                raise NprError(f"name template: '{name}' (from {inp}) leaves the output folder {out_dir}")
            if key in owner:
                raise NprError(f"output name collision: {owner[key]} and {inp} both write {path} "
                               "(add {ext}, {parent} or {index} to the name template)")
            owner[key] = inp
            outs.append((path, fmt))
        jobs.append(Job(i, inp, outs, added[i]))
    return jobs


def naming_note(jobs: list[Job]) -> str:
    """What the default name added to keep names apart, for the summary line ("" if nothing)."""
    by_what: dict[str, list[str]] = defaultdict(list)
    for job in jobs:
        if job.added:
            by_what[job.added].append(Path(job.outputs[0][0]).name)
    parts = [f"{what} added to {len(names)} ({', '.join(names[:2])}{', ...' if len(names) > 2 else ''})"
             for what, names in by_what.items()]
    return "; names kept apart: " + "; ".join(parts) if parts else ""


def take_shard(jobs: list[Job], shard: tuple[int, int] | None) -> list[Job]:
    if shard is None:
        return jobs
    i, n = shard
    return [j for j in jobs if j.index % n == i - 1]


# ------------------------------------------------------------------ worker ---

# ----------------------------------------------------------- what made an output ---

def _sha256_file(path: str, h=None) -> str:
    h = h or hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def render_digest(input_path: str, opt: BatchOptions) -> str | None:
    """sha256 of what an input's outputs are made from: the input's bytes, the style, the
    drawing options and the npr version. None when the input cannot be read (it is then
    rendered, and fails with the reader's error)."""
    from nprcli import __version__
    from nprcli.style.schema import style_hash

    recipe = {"npr": __version__, "style": style_hash(opt.style), "camera": opt.camera, "size": opt.size,
              "lines": opt.lines, "hidden": opt.hidden, "seed": opt.seed}
    h = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode())
    try:
        return _sha256_file(input_path, h)
    except OSError:
        return None


def sidecar_path(output: str) -> str:
    """Where the record of what made ``output`` lives: a hidden file beside it."""
    p = Path(output)
    return str(p.with_name(f".{p.name}.npr.json"))


def sidecar_bytes(digest: str, output_sha256: str) -> bytes:
    from nprcli import __version__

    return (json.dumps({"npr": __version__, "made_from": digest, "sha256": output_sha256}) + "\n").encode()


def is_trusted(output: str, digest: str | None) -> bool:
    """``output`` exists, is complete (the bytes its sidecar recorded) and was made from
    ``digest``: an output that is missing, empty, edited, or stale is not."""
    if digest is None:
        return False
    try:
        rec = json.loads(Path(sidecar_path(output)).read_text())
        return (isinstance(rec, dict) and rec.get("made_from") == digest
                and rec.get("sha256") == _sha256_file(output))
    except (OSError, ValueError):
        return False


# ------------------------------------------------------------------ worker ---

def render_one(input_path: str, outputs: list, style, camera: dict, size, lines, hidden: bool,
               seed, digest: str | None = None) -> dict:
    """Render one input; never raises. Returns a manifest record (plain JSON-able dict).

    The outputs and, with ``digest``, their sidecars are replaced as one set. Top-level and
    argument-plain on purpose: it is pickled by reference for process pools ("spawn") and
    Dask workers.
    """
    t0 = time.perf_counter()
    rec = {"input": input_path, "status": "ok", "outputs": [p for p, _ in outputs], "counts": {},
           "seconds": 0.0, "error": None}
    try:
        from nprcli.request import CameraSpec, RenderRequest, render

        for path, _ in outputs:
            folder = os.path.dirname(path)
            if folder and not os.path.isdir(folder):
                try:
                    os.makedirs(folder, exist_ok=True)
                except OSError as exc:
                    raise NprError(f"{path}: cannot create output folder ({exc.strerror})") from None
        req = RenderRequest(input_path, [tuple(o) for o in outputs], style, CameraSpec(**camera),
                            tuple(size) if size else None, list(lines) if lines else None,
                            bool(hidden), seed)
        with OutputSet() as staged:
            stats = render(req, outputs=staged)
            for path, sha in list(staged.digests().items()) if digest else ():
                staged.add(sidecar_path(path), sidecar_bytes(digest, sha))
            staged.commit()
        rec["counts"] = dict(stats.get("counts", {}))
    except NprError as exc:
        rec.update(status="failed", error=_one_line(str(exc), input_path))
    except MemoryError:
        rec.update(status="failed", error=f"{input_path}: out of memory")
    except Exception as exc:  # a bug or a third-party failure must not stop the batch
        rec.update(status="failed", error=_one_line(f"internal error: {type(exc).__name__}: {exc}", input_path))
    if rec["status"] == "failed":
        rec["outputs"] = []
    rec["seconds"] = round(time.perf_counter() - t0, 3)
    return rec


def _one_line(msg: str, input_path: str) -> str:
    lines = [ln.strip() for ln in str(msg).splitlines() if ln.strip()]
    msg = lines[0] if lines else "unknown error"
    if input_path not in msg:
        msg = f"{input_path}: {msg}"
    return msg[:500]


# ---------------------------------------------------------------- running ---

@dataclass
class BatchOptions:
    style: object                                   # nprcli.style.Style
    camera: dict = field(default_factory=dict)      # CameraSpec fields
    size: tuple | None = None
    lines: list | None = None
    hidden: bool = False
    seed: int | None = None
    jobs: int = 1
    skip_existing: bool = False
    scheduler: str | None = None


def default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _args(job: Job, opt: BatchOptions, digest: str | None = None) -> tuple:
    return (job.input, [list(o) for o in job.outputs], opt.style, dict(opt.camera),
            opt.size, opt.lines, opt.hidden, opt.seed, digest)


def _died(job: Job, exc: BaseException) -> dict:
    text = str(exc).strip().splitlines()
    why = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    return {"input": job.input, "status": "failed", "outputs": [], "counts": {}, "seconds": 0.0,
            "error": f"{job.input}: worker died ({why})"[:500]}


def run_batch(jobs: list[Job], opt: BatchOptions,
              on_result: Callable[[int, int, dict], None] | None = None,
              fn: Callable = render_one) -> list[dict]:
    """Run every job; returns one record per job, in job order. ``on_result(done, total, rec)``."""
    records: dict[int, dict] = {}
    pending: list[Job] = []
    total = len(jobs)

    def done(job: Job, rec: dict):
        records[job.index] = rec
        if on_result:
            on_result(len(records), total, rec)

    digests: dict[int, str | None] = {}
    for job in jobs:
        digests[job.index] = digest = render_digest(job.input, opt)
        if opt.skip_existing and all(is_trusted(p, digest) for p, _ in job.outputs):
            done(job, {"input": job.input, "status": "skipped", "outputs": [p for p, _ in job.outputs],
                       "counts": {}, "seconds": 0.0, "error": None})
        else:
            pending.append(job)

    if opt.scheduler:
        _run_dask(pending, opt, done, digests)
    elif opt.jobs <= 1 or len(pending) <= 1:
        for job in pending:
            done(job, fn(*_args(job, opt, digests[job.index])))
    else:
        _run_pool(pending, opt, done, fn, digests)
    return [records[j.index] for j in jobs]


def _run_pool(pending: list[Job], opt: BatchOptions, done, fn: Callable = render_one,
              digests: dict | None = None) -> None:
    """Spawn-based process pool. A worker that crashes (segfault, OOM kill) breaks the pool and
    every job in flight; those are retried once in a fresh pool, then each alone in its own
    process, so only the model that really kills its process is marked failed."""
    digests = digests or {}
    broken = _pool_pass(pending, opt, done, fn, min(opt.jobs, len(pending)), digests)
    if broken:
        broken = _pool_pass(broken, opt, done, fn, min(opt.jobs, len(broken)), digests)
    for job in broken:
        left = _pool_pass([job], opt, done, fn, 1, digests)
        for j in left:
            done(j, _died(j, left[j]))


def _pool_pass(jobs: list[Job], opt: BatchOptions, done, fn: Callable, workers: int, digests: dict) -> dict:
    """Run jobs in one pool; returns {job: exception} for the jobs lost to a broken pool."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    lost: dict = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(fn, *_args(job, opt, digests.get(job.index))): job for job in jobs}
        try:
            for fut in as_completed(futures):
                job = futures[fut]
                try:
                    rec = fut.result()
                except BrokenProcessPool as exc:
                    lost[job] = exc
                    continue
                except Exception as exc:  # e.g. an unpicklable result: count it, go on
                    rec = _died(job, exc)
                done(job, rec)
        except KeyboardInterrupt:
            for fut in futures:
                fut.cancel()
            raise
    return lost


def _absolute(job: Job) -> Job:
    return Job(job.index, os.path.abspath(job.input), [(os.path.abspath(p), f) for p, f in job.outputs])


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _probe_tcp(address: str, seconds: float) -> None:
    """A refused or unroutable TCP address fails at once (Dask would retry until its timeout)."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp":
        return
    try:
        host, port = parts.hostname, parts.port or 8786
    except ValueError:
        host = None
    if not host:
        raise NprError(f"scheduler {address}: not a HOST:PORT address")
    try:
        socket.create_connection((host, port), timeout=seconds).close()
    except TimeoutError:
        raise NprError(f"scheduler {address}: no answer within {seconds:g} s") from None
    except OSError as exc:
        raise NprError(f"scheduler {address}: cannot connect ({exc.strerror or _first_line(exc)})") from None


def probe_scheduler(address: str, seconds: float = SCHEDULER_SECONDS) -> None:
    """Fail within about ``seconds`` unless a Dask scheduler answers at ``address``: a Client
    on a port that accepts connections but never answers waits forever."""
    import asyncio

    from distributed.comm import connect

    async def identify():
        comm = await connect(address, timeout=seconds)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    _probe_tcp(address, seconds)
    try:
        reply = asyncio.run(asyncio.wait_for(identify(), seconds))
    except (TimeoutError, asyncio.TimeoutError):
        raise NprError(f"scheduler {address}: no answer within {seconds:g} s") from None
    except Exception as exc:  # refused, reset, or something not Dask answering (garbage frames)
        raise NprError(f"scheduler {address}: cannot connect ({_first_line(exc)})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise NprError(f"scheduler {address}: what answers is not a Dask scheduler")


def connect_scheduler(address: str):
    """A Dask Client on ``address``, or one NprError line within seconds."""
    from dask.distributed import Client

    probe_scheduler(address)
    hook = sys.unraisablehook
    # a Client that failed to start complains from __del__ when collected: it is reported here
    sys.unraisablehook = lambda unraisable: None
    try:
        try:
            return Client(address, timeout=f"{SCHEDULER_SECONDS + 2:g}s", set_as_default=False)
        except Exception as exc:
            why = _first_line(exc)
        gc.collect()
    finally:
        sys.unraisablehook = hook
    raise NprError(f"scheduler {address}: cannot connect ({why})")


def _run_dask(pending: list[Job], opt: BatchOptions, done, digests: dict | None = None) -> None:
    try:
        from dask.distributed import as_completed
    except ImportError:
        raise NprError("a Dask scheduler needs 'pip install npr[dask]'") from None
    client = connect_scheduler(opt.scheduler)
    digests = digests or {}
    try:
        if not pending:
            return
        # workers may run elsewhere with another working folder: send absolute paths
        columns = list(zip(*(_args(_absolute(job), opt, digests.get(job.index)) for job in pending)))
        futures = client.map(render_one, *columns, pure=False)
        by_key = {f.key: job for f, job in zip(futures, pending)}
        for fut in as_completed(futures, loop=client.loop):
            job = by_key[fut.key]
            try:
                rec = fut.result()
            except Exception as exc:  # the task itself never raises; this is a lost worker
                rec = _died(job, exc)
            rec["input"] = job.input
            if rec["status"] == "ok":
                rec["outputs"] = [p for p, _ in job.outputs]
            done(job, rec)
    finally:
        client.close()


# ---------------------------------------------------------------- reports ---

def summary(records: list[dict]) -> tuple[str, list[str]]:
    n = {s: sum(r["status"] == s for r in records) for s in ("ok", "skipped", "failed")}
    head = f"rendered {n['ok']}, skipped {n['skipped']}, failed {n['failed']}"
    return head, [r["error"] for r in records if r["status"] == "failed"]


def exit_code(records: list[dict]) -> int:
    return EXIT_FAILED if any(r["status"] == "failed" for r in records) else EXIT_OK


def write_manifest(path: str, records: list[dict]) -> None:
    text = "".join(json.dumps(r, sort_keys=False) + "\n" for r in records)
    write_atomic(path, text.encode())


def prepare_manifest_dest(path: str) -> None:
    """Create the manifest's folder, as the output folder is, and check the file can be written."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise NprError(f"{path}: cannot create the manifest folder ({exc.strerror})") from None
    check_destination(path)


class Progress:
    """``\\r[12/40] bunny.obj ok`` on one stderr line."""

    def __init__(self, stream=None, enabled: bool = True):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self._width = 0

    def __call__(self, done: int, total: int, rec: dict) -> None:
        if not self.enabled:
            return
        text = f"[{done}/{total}] {os.path.basename(rec['input'])} {rec['status']}"
        pad = max(0, self._width - len(text))
        self._width = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._width:
            self.stream.write("\n")
            self.stream.flush()
