"""Batch rendering: many models, one style, one output folder.

The plan is made up front and checked before any work starts: inputs are expanded (files,
folders, globs), sorted and deduplicated; every input gets its output names from a template;
two inputs that would write the same file are a usage error.  Then each input is rendered by
:func:`render_one` -- a top-level function taking plain picklable arguments, so the same job
runs in-process (``--jobs 1``), in a spawn-based process pool, or on a Dask cluster
(:mod:`nprcli.cluster`).  One bad model never stops the batch: its error is recorded and the
rest render.  Inputs and the output folder may be fsspec URLs (:mod:`nprcli.storage`).
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import os
import statistics
import string
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from nprcli import storage
from nprcli.errors import NprError
from nprcli.output.atomic import OutputSet

MESH_EXTS = (".obj", ".off", ".ply", ".stl", ".glb", ".gltf")
NAME_FIELDS = ("stem", "ext", "style", "frame", "parent", "index")
DEFAULT_TEMPLATE = "{stem}-{style}"
# what the default name adds, first that works, to inputs that would otherwise write one file
KEEP_APART = (("the extension", "{stem}-{ext}-{style}"), ("the folder", "{parent}-{stem}-{style}"),
              ("the folder and the extension", "{parent}-{stem}-{ext}-{style}"),
              ("the index", "{stem}-{index}-{style}"))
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
    urls: list[str] = []
    for pat in patterns:
        if storage.is_url(pat):
            urls += storage.expand_url(pat, _is_mesh)
        elif os.path.isdir(pat):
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
    for u in sorted(urls):
        seen.setdefault(storage.normalize(u), u)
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
              "parent": storage.parent_name(input_path), "index": index}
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
    root = storage.key(out_dir)
    owner: dict[str, str] = {}
    jobs = []
    for i, inp in enumerate(inputs):
        name = names[i]
        if not name or os.path.isabs(name) or name.startswith(("/", "\\")):
            raise NprError(f"name template: '{name}' (from {inp}) must be a relative file name")
        outs = []
        for fmt in formats:
            path = storage.join(out_dir, f"{name}.{fmt}")
            key = storage.key(path)
            if not storage.inside(root, key):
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
            by_what[job.added].append(storage.basename(job.outputs[0][0]))
    parts = [f"{what} added to {len(names)} ({', '.join(names[:2])}{', ...' if len(names) > 2 else ''})"
             for what, names in by_what.items()]
    return "; names kept apart: " + "; ".join(parts) if parts else ""


def take_shard(jobs: list[Job], shard: tuple[int, int] | None) -> list[Job]:
    if shard is None:
        return jobs
    i, n = shard
    return [j for j in jobs if j.index % n == i - 1]


# ----------------------------------------------------------- what made an output ---

def _sha256_file(path: str, h=None) -> str:
    h = h or hashlib.sha256()
    if storage.is_url(path):
        h.update(storage.read_bytes(path))
        return h.hexdigest()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _recipe_digest(input_path: str, style, camera: dict, size, lines, hidden: bool, seed) -> str | None:
    from nprcli import __version__
    from nprcli.style.schema import style_hash

    recipe = {"npr": __version__, "style": style_hash(style), "camera": camera, "size": size,
              "lines": lines, "hidden": hidden, "seed": seed}
    h = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode())
    try:
        return _sha256_file(input_path, h)
    except (OSError, NprError):
        return None


def render_digest(input_path: str, opt: BatchOptions) -> str | None:
    """sha256 of what an input's outputs are made from: the input's bytes, the style, the
    drawing options and the npr version. None when the input cannot be read (it is then
    rendered, and fails with the reader's error)."""
    return _recipe_digest(input_path, opt.style, opt.camera, opt.size, opt.lines, opt.hidden, opt.seed)


def sidecar_path(output: str) -> str:
    """Where the record of what made ``output`` lives: a hidden file beside it."""
    if storage.is_url(output):
        head, _, name = output.rpartition("/")
        return f"{head}/.{name}.npr.json"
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
        side = sidecar_path(output)
        text = storage.read_bytes(side) if storage.is_url(side) else Path(side).read_bytes()
        rec = json.loads(text)
        return (isinstance(rec, dict) and rec.get("made_from") == digest
                and rec.get("sha256") == _sha256_file(output))
    except (OSError, ValueError, NprError):
        return False


# ------------------------------------------------------------------ worker ---

def render_one(input_path: str, outputs: list, style, camera: dict, size, lines, hidden: bool,
               seed, digest: str | None = None) -> dict:
    """Render one input; never raises. Returns a manifest record (plain JSON-able dict).

    The outputs and, with ``digest``, their sidecars are replaced as one set. An input URL is
    fetched to a temporary file first; for one, ``digest`` None means "compute it here, from
    the fetched bytes" (the batch's own process does not download every input to hash it).
    Top-level and argument-plain on purpose: it is pickled by reference for process pools
    ("spawn") and Dask workers.
    """
    t0 = time.perf_counter()
    rec = {"input": input_path, "status": "ok", "outputs": [p for p, _ in outputs], "counts": {},
           "seconds": 0.0, "error": None}
    names: dict[str, str] = {}       # temporary local path -> the URL it stands in for (in errors)
    try:
        from nprcli.request import CameraSpec, RenderRequest, render

        with storage.fetched(input_path) as local_input, _staging(outputs) as (staged, local_outputs, stand_ins):
            names = {local_input: input_path, **stand_ins}
            if digest is None and local_input != input_path:
                digest = _recipe_digest(local_input, style, camera, size, lines, hidden, seed)
            req = RenderRequest(local_input, local_outputs, style, CameraSpec(**camera),
                                tuple(size) if size else None, list(lines) if lines else None,
                                bool(hidden), seed)
            stats = render(req, outputs=staged)
            for path, sha in list(staged.digests().items()) if digest else ():
                staged.add(sidecar_path(path), sidecar_bytes(digest, sha))
            staged.commit()
        rec["counts"] = dict(stats.get("counts", {}))
    except NprError as exc:
        rec.update(status="failed", error=_one_line(_renamed(str(exc), names), input_path))
    except MemoryError:
        rec.update(status="failed", error=f"{input_path}: out of memory")
    except Exception as exc:  # a bug or a third-party failure must not stop the batch
        why = _renamed(f"internal error: {type(exc).__name__}: {exc}", names)
        rec.update(status="failed", error=_one_line(why, input_path))
    if rec["status"] == "failed":
        rec["outputs"] = []
    rec["seconds"] = round(time.perf_counter() - t0, 3)
    return rec


@contextlib.contextmanager
def _staging(outputs: list):
    """(output set, the (path, format) outputs to render to, {stand-in path: URL}): local
    outputs are staged beside their targets (folders created); URL outputs are rendered to
    stand-in local paths and held in memory until written (:class:`nprcli.storage.RemoteOutputSet`)."""
    urls = [p for p, _ in outputs if storage.is_url(p)]
    if urls:
        if len(urls) != len(outputs):
            raise NprError(f"{urls[0]}: a job writes URLs and local files at once")
        with storage.RemoteOutputSet(urls) as remote:
            yield remote, [(remote.stand_in(p), fmt) for p, fmt in outputs], remote.names()
        return
    for path, _ in outputs:
        folder = os.path.dirname(path)
        if folder and not os.path.isdir(folder):
            try:
                os.makedirs(folder, exist_ok=True)
            except OSError as exc:
                raise NprError(f"{path}: cannot create output folder ({exc.strerror})") from None
    with OutputSet() as staged:
        yield staged, [tuple(o) for o in outputs], {}


def _renamed(msg: str, names: dict[str, str]) -> str:
    """``msg`` with every temporary local path replaced by what it stands in for."""
    for local, url in sorted(names.items(), key=lambda kv: -len(kv[0])):
        if local != url:
            msg = msg.replace(local, url)
    return msg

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
              fn: Callable = render_one,
              on_workers: Callable[[int], None] | None = None) -> list[dict]:
    """Run every job; returns one record per job, in job order. ``on_result(done, total, rec)``
    as each finishes; ``on_workers(n)`` once it is known how many inputs render at a time."""
    records: dict[int, dict] = {}
    pending: list[Job] = []
    total = len(jobs)

    def done(job: Job, rec: dict):
        records[job.index] = rec
        if on_result:
            on_result(len(records), total, rec)

    digests: dict[int, str | None] = {}
    for job in jobs:
        # a URL input is hashed where it is fetched anyway, unless it must be hashed to skip it
        here = opt.skip_existing or not storage.is_url(job.input)
        digests[job.index] = digest = render_digest(job.input, opt) if here else None
        if opt.skip_existing and all(is_trusted(p, digest) for p, _ in job.outputs):
            done(job, {"input": job.input, "status": "skipped", "outputs": [p for p, _ in job.outputs],
                       "counts": {}, "seconds": 0.0, "error": None})
        else:
            pending.append(job)

    workers = on_workers or (lambda n: None)
    if opt.scheduler:
        _run_dask(pending, opt, done, digests, workers)
    elif opt.jobs <= 1 or len(pending) <= 1:
        workers(1)
        for job in pending:
            done(job, fn(*_args(job, opt, digests[job.index])))
    else:
        workers(min(opt.jobs, len(pending)))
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
    def absolute(path: str) -> str:
        return path if storage.is_url(path) else os.path.abspath(path)

    return Job(job.index, absolute(job.input), [(absolute(p), f) for p, f in job.outputs])


def _run_dask(pending: list[Job], opt: BatchOptions, done, digests: dict | None = None,
              on_workers: Callable[[int], None] = lambda n: None) -> None:
    """Every job on the Dask cluster of ``opt.scheduler`` (an address, or ``local[:N]``), once
    each worker's npr version is checked."""
    from nprcli import cluster

    digests = digests or {}
    with cluster.dask_client(opt.scheduler, opt.jobs) as client:
        from dask.distributed import as_completed

        cluster.check_versions(client)
        if not pending:
            return
        on_workers(max(1, sum(client.nthreads().values())))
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


# ---------------------------------------------------------------- reports ---

def summary(records: list[dict]) -> tuple[str, list[str]]:
    n = {s: sum(r["status"] == s for r in records) for s in ("ok", "skipped", "failed")}
    head = f"rendered {n['ok']}, skipped {n['skipped']}, failed {n['failed']}"
    return head, [r["error"] for r in records if r["status"] == "failed"]


def exit_code(records: list[dict]) -> int:
    return EXIT_FAILED if any(r["status"] == "failed" for r in records) else EXIT_OK


class Progress:
    """The batch's progress on stderr: on a terminal one line rewritten in place,
    ``\\r[12/40] bunny.obj ok, ETA 1m05s``; elsewhere (``--progress`` into a file or a pipe)
    the same text as one plain line per input.

    The ETA is the median wall time of the inputs rendered so far (ok or failed; skipped ones
    take none) times the inputs left, divided by how many render at a time (:meth:`set_workers`,
    at most the inputs left)."""

    def __init__(self, stream=None, enabled: bool = True):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = _isatty(self.stream)
        self.workers = 1
        self._seconds: list[float] = []
        self._width = 0

    def set_workers(self, n: int) -> None:
        self.workers = max(1, int(n))

    def eta(self, left: int) -> float | None:
        """Seconds until the ``left`` inputs still to do are done; None before any timing."""
        if left <= 0 or not self._seconds:
            return None
        return statistics.median(self._seconds) * left / min(self.workers, left)

    def __call__(self, done: int, total: int, rec: dict) -> None:
        if rec["status"] != "skipped":
            self._seconds.append(float(rec.get("seconds") or 0.0))
        if not self.enabled:
            return
        text = f"[{done}/{total}] {storage.basename(rec['input'])} {rec['status']}"
        eta = self.eta(total - done)
        if eta is not None:
            text += f", ETA {format_seconds(eta)}"
        if not self.tty:
            self.stream.write(text + "\n")
        else:
            pad = max(0, self._width - len(text))
            self._width = len(text)
            self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):   # no isatty, or a closed stream
        return False


def format_seconds(seconds: float) -> str:
    """``7s``, ``1m05s``, ``2h03m`` (rounded up to the next whole second)."""
    s = max(0, int(-(-seconds // 1)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"
