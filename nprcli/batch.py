"""Batch rendering: many models, one style, one output folder.

The plan is made up front and checked before any work starts: inputs are expanded (files,
folders, globs), sorted and deduplicated; every input gets its output names from a template;
two inputs that would write the same file are a usage error.  Then each input is rendered by
:func:`render_one` -- a top-level function taking plain picklable arguments, so the same job
runs in-process (``--jobs 1``), in a spawn-based process pool, or on a Dask cluster.  One bad
model never stops the batch: its error is recorded and the rest render.
"""

from __future__ import annotations

import glob
import json
import os
import string
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from nprcli.errors import NprError
from nprcli.output.atomic import write_atomic

MESH_EXTS = (".obj", ".off", ".ply", ".stl", ".glb", ".gltf")
NAME_FIELDS = ("stem", "style", "frame", "parent", "index")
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


def check_template(template: str) -> None:
    try:
        parsed = list(string.Formatter().parse(template))
    except ValueError as exc:
        raise NprError(f"name template: bad template '{template}' ({exc})") from None
    names = [f for _, f, _, _ in parsed if f is not None]
    for f in names:
        if f == "" or f.isdigit():
            raise NprError(f"name template: positional field '{{{f}}}' in '{template}' (use {{stem}}, {{style}}, ...)")
        base = f.split(".")[0].split("[")[0]
        if base not in NAME_FIELDS:
            raise NprError(f"name template: unknown field '{{{f}}}' in '{template}' (known: "
                           + ", ".join("{%s}" % n for n in NAME_FIELDS) + ")")


def output_name(template: str, input_path: str, style_name: str, index: int, frame: int = 0) -> str:
    p = Path(input_path)
    fields = {"stem": p.stem, "style": style_name, "frame": frame,
              "parent": Path(os.path.abspath(input_path)).parent.name, "index": index}
    try:
        return template.format(**fields)
    except (ValueError, KeyError, IndexError, AttributeError, TypeError) as exc:
        raise NprError(f"name template: cannot fill template '{template}' ({exc})") from None


def plan(inputs: list[str], out_dir: str, template: str, style_name: str,
         formats: list[str]) -> list[Job]:
    """One Job per input, output names filled in; raises NprError on any name collision."""
    check_template(template)
    root = os.path.normcase(os.path.abspath(out_dir))
    owner: dict[str, str] = {}
    jobs = []
    for i, inp in enumerate(inputs):
        name = output_name(template, inp, style_name, i)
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
                               "(add {parent} or {index} to --name)")
            owner[key] = inp
            outs.append((path, fmt))
        jobs.append(Job(i, inp, outs))
    return jobs


def take_shard(jobs: list[Job], shard: tuple[int, int] | None) -> list[Job]:
    if shard is None:
        return jobs
    i, n = shard
    return [j for j in jobs if j.index % n == i - 1]


# ------------------------------------------------------------------ worker ---

def render_one(input_path: str, outputs: list, style, camera: dict, size, lines, hidden: bool,
               seed) -> dict:
    """Render one input; never raises. Returns a manifest record (plain JSON-able dict).

    Top-level and argument-plain on purpose: it is pickled by reference for process pools
    ("spawn") and Dask workers.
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
        stats = render(req)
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


def _args(job: Job, opt: BatchOptions) -> tuple:
    return (job.input, [list(o) for o in job.outputs], opt.style, dict(opt.camera),
            opt.size, opt.lines, opt.hidden, opt.seed)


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

    for job in jobs:
        if opt.skip_existing and all(os.path.exists(p) for p, _ in job.outputs):
            done(job, {"input": job.input, "status": "skipped", "outputs": [p for p, _ in job.outputs],
                       "counts": {}, "seconds": 0.0, "error": None})
        else:
            pending.append(job)

    if opt.scheduler:
        _run_dask(pending, opt, done)
    elif opt.jobs <= 1 or len(pending) <= 1:
        for job in pending:
            done(job, fn(*_args(job, opt)))
    else:
        _run_pool(pending, opt, done, fn)
    return [records[j.index] for j in jobs]


def _run_pool(pending: list[Job], opt: BatchOptions, done, fn: Callable = render_one) -> None:
    """Spawn-based process pool. A worker that crashes (segfault, OOM kill) breaks the pool and
    every job in flight; those are retried once in a fresh pool, then each alone in its own
    process, so only the model that really kills its process is marked failed."""
    broken = _pool_pass(pending, opt, done, fn, min(opt.jobs, len(pending)))
    if broken:
        broken = _pool_pass(broken, opt, done, fn, min(opt.jobs, len(broken)))
    for job in broken:
        left = _pool_pass([job], opt, done, fn, 1)
        for j in left:
            done(j, _died(j, left[j]))


def _pool_pass(jobs: list[Job], opt: BatchOptions, done, fn: Callable, workers: int) -> dict:
    """Run jobs in one pool; returns {job: exception} for the jobs lost to a broken pool."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    lost: dict = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(fn, *_args(job, opt)): job for job in jobs}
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


def _run_dask(pending: list[Job], opt: BatchOptions, done) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise NprError("a Dask scheduler needs 'pip install npr[dask]'") from None
    try:
        client = Client(opt.scheduler, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise NprError(f"scheduler {opt.scheduler}: cannot connect ({why})") from None
    try:
        if not pending:
            return
        # workers may run elsewhere with another working folder: send absolute paths
        columns = list(zip(*(_args(_absolute(job), opt) for job in pending)))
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


def check_manifest_dest(path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise NprError(f"{path}: manifest folder '{os.path.dirname(path) or '.'}' does not exist")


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
