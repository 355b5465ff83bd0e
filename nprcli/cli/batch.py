"""``npr batch``: render many models with one style into one folder (see docs/batch.md).

Registered on the main group in ``nprcli.cli.app``. The command handles its own
:class:`NprError` (one ``npr: error:`` line, exit 2).
"""

from __future__ import annotations

import os
import sys

import click

from nprcli.cli.options import (
    ReportingCommand,
    floats as _floats,
    lines as _lines,
    quiet_warnings,
    size as _size,
    verbosity,
    verbosity_options,
)
from nprcli.errors import NprError


def parse_shard(text: str | None) -> tuple[int, int] | None:
    """``"I/N"`` (1-based) -> (I, N); None -> None."""
    if text is None:
        return None
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise NprError(f"--shard: expected I/N, e.g. 2/8, got '{text}'") from None
    if n < 1 or not 1 <= i <= n:
        raise NprError(f"--shard: need 1 <= I <= N, got '{text}'")
    return i, n


def parse_formats(text: str) -> list[str]:
    from nprcli.drawing import FORMATS

    fmts: list[str] = []
    for f in (v.strip().lower() for v in text.split(",")):
        if not f:
            continue
        if f not in FORMATS:
            raise NprError(f"--format: unknown format '{f}' (known: {', '.join(FORMATS)})")
        if f not in fmts:
            fmts.append(f)
    if not fmts:
        raise NprError("--format: no format given (use svg, png, json or a comma list)")
    return fmts



@click.command(cls=ReportingCommand)
@click.argument("inputs", nargs=-1, required=True)
@click.option("--style", default=None, help="Bundled style name or a style YAML file (see 'npr style list').")
@click.option("--out-dir", "-d", "out_dir", required=True,
              help="Folder for the outputs (created if missing), or a URL: s3://bucket/out, gs://..., file://...")
@click.option("--format", "formats", default="svg", show_default=True,
              help="Comma list of output formats: svg, png, json.")
@click.option("--name", "template", default=None,
              help="Output name template, without extension. Fields: {stem} {ext} {style} {frame} {parent} "
                   "{index}. Default {stem}-{style}, with the extension or folder added where two inputs "
                   "would collide.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
              help="Parallel worker processes (default: the usable cores).")
@click.option("--manifest", default=None,
              help="Write one JSON line per input to this .jsonl file (or URL), as each input finishes.")
@click.option("--skip-existing", is_flag=True,
              help="Skip inputs whose outputs all exist, complete, from the same input, style, options and npr.")
@click.option("--shard", default=None, help="I/N: take only every N-th input, starting at the I-th (1-based).")
@click.option("--progress/--no-progress", default=None,
              help="Progress line on stderr (default: only when stderr is a terminal).")
@click.option("--scheduler", default=None,
              help="Dask scheduler ADDRESS (tcp://host:8786): run the batch on that cluster; local or local:N "
                   "starts a cluster of N worker processes here (default: --jobs, or the usable cores).")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Random seed for jitter (default 0).")
@click.option("--view", callback=_floats(2), help="AZ,EL in degrees: orbit about each model's centre.")
@click.option("--up", callback=_floats(3), default="0,1,0", show_default=True, help="Up vector X,Y,Z.")
@click.option("--fov", type=click.FloatRange(0.01, 179), default=30.0, show_default=True,
              help="Vertical field of view, degrees.")
@click.option("--ortho", is_flag=True, help="Orthographic camera.")
@click.option("--size", callback=_size, help="Image size WxH in pixels (default 1024x1024).")
@click.option("--margin", type=click.FloatRange(0, 0.45), default=None,
              help="Margin as a fraction of the image (default 0.05).")
@click.option("--lines", callback=_lines, help="Comma list of line types, e.g. contour,crease (overrides the style).")
@click.option("--hidden", is_flag=True, help="Also draw hidden lines (grey, dashed, own layer).")
@verbosity_options
def batch(inputs, style, out_dir, formats, template, jobs, manifest, skip_existing, shard, progress,
          scheduler, seed, view, up, fov, ortho, size, margin, lines, hidden, verbose, quiet):
    """Render every model in INPUTS (files, folders, globs, or URLs of them) with one style into OUT_DIR.

    Folders are searched recursively for .obj .off .ply .stl .glb .gltf files; globs are
    expanded with ** support (quote them). Output names are checked for collisions before
    any work starts. A model that fails does not stop the batch; the exit code is 0 when
    every input rendered or was skipped, 3 when any failed, 2 for usage errors. -q: only the
    failures on stderr (no progress, no summary); -v: a line per input even off a terminal.
    """
    level = verbosity(click.get_current_context())
    try:
        with quiet_warnings(level):
            code = _run(inputs, style, out_dir, formats, template, jobs, manifest, skip_existing, shard,
                        progress, scheduler, seed, view, up, fov, ortho, size, margin, lines, hidden, level)
    except NprError as exc:
        click.echo(f"npr: error: {exc}", err=True)
        sys.exit(exc.exit_code)
    sys.exit(code)


def _run(inputs, style, out_dir, formats, template, jobs, manifest, skip_existing, shard, progress,
         scheduler, seed, view, up, fov, ortho, size, margin, lines, hidden, level="normal") -> int:
    from nprcli import batch as b, manifest as m, storage
    from nprcli.style.schema import load_style

    inputs = [storage.localize(p) for p in inputs]
    out_dir = storage.localize(out_dir)
    manifest = storage.localize(manifest) if manifest else None
    urls = _check_urls([("--out-dir", out_dir), ("--manifest", manifest)] + [("", p) for p in inputs])
    st = load_style(style)
    fmts = parse_formats(formats)
    shard_spec = parse_shard(shard)
    paths = b.expand_inputs(inputs)
    all_jobs = b.plan(paths, out_dir, template, st.name, fmts)   # collisions over ALL inputs
    todo = b.take_shard(all_jobs, shard_spec)
    jobs = _jobs_for([u for u in urls if u != manifest], jobs, scheduler)   # the manifest is written here
    if not storage.is_url(out_dir):
        if os.path.exists(out_dir) and not os.path.isdir(out_dir):
            raise NprError(f"--out-dir {out_dir}: exists and is not a folder")
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as exc:
            raise NprError(f"--out-dir {out_dir}: cannot create folder ({exc.strerror})") from None
    if manifest:
        m.prepare(manifest)

    opt = b.BatchOptions(style=st, camera={"view": view, "up": up, "fov": fov, "ortho": ortho,
                                           "margin": margin},
                         size=size, lines=lines, hidden=hidden, seed=seed,
                         jobs=jobs or b.default_jobs(), skip_existing=skip_existing,
                         scheduler=scheduler)
    if progress is None:
        progress = level == "verbose" or (level == "normal" and sys.stderr.isatty())
    show = progress
    bar = b.Progress(sys.stderr, enabled=show)
    log = m.Manifest(manifest) if manifest else None

    def finished(done: int, total: int, rec: dict) -> None:
        if log:
            log.append(rec)
        bar(done, total, rec)

    def started(workers: int) -> None:
        bar.set_workers(workers)
        if log:
            log.start()

    try:
        records = b.run_batch(todo, opt, on_result=finished, on_workers=started)
    except BaseException:
        if log:
            log.abandon()
        raise
    finally:
        bar.close()
    if log:
        log.finish(records)
    head, failures = b.summary(records)
    if level != "quiet":
        click.echo(head + b.naming_note(todo), err=True)
    for err in failures:
        click.echo(f"  failed: {err}", err=True)
    return b.exit_code(records)


def _check_urls(named: list[tuple[str, str | None]]) -> list[str]:
    """Before anything is read or made: every URL's backend is installed (one error line naming
    the package). Returns the URLs."""
    from nprcli import storage

    urls = []
    for flag, path in named:
        if path and storage.is_url(path):
            try:
                storage.filesystem(path)
            except NprError as exc:
                raise NprError(f"{flag} {exc}" if flag else str(exc)) from None
            urls.append(path)
    return urls


def _jobs_for(urls: list[str], jobs: int | None, scheduler: str | None) -> int | None:
    """--jobs, or 1 when a URL's filesystem lives in this process's memory (``memory://``):
    other processes would not see it, so asking for them is an error."""
    from nprcli import storage

    local = [u for u in urls if storage.in_process_only(u)]
    if not local:
        return jobs
    if scheduler or (jobs or 1) > 1:
        raise NprError(f"{local[0]}: an in-memory filesystem is seen by this process only "
                       "(use --jobs 1, without --scheduler)")
    return 1
