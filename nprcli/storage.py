"""Batch inputs and outputs named by fsspec URLs (``s3://``, ``gs://``, ``memory://``, ...).

A path without a ``SCHEME://`` prefix is a local path and never reaches fsspec (nor does
``file://``, which is made a local path by :func:`localize`, so local outputs keep the
temporary-and-rename of :mod:`nprcli.output.atomic`). For a URL:

- an input is copied to a temporary file of the same name and read by the normal loaders;
- an output set is held in memory until the render has made every member, then each object is
  written whole with one put (object stores show an object only once it is complete) or, on
  other backends, to a temporary name that is then moved over the target;
- every call to the filesystem is retried on transient errors (connection reset, timeout) a
  few times with a short backoff, never on a missing file, a refused permission or a bad
  argument.

fsspec and its backends are optional (``pip install 'npr[storage]'``, ``'npr[s3]'``,
``'npr[gcs]'``): a URL whose backend is missing is one NprError line naming the package.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import posixpath
import re
import shutil
import tempfile
import time
import uuid
from typing import Callable, Iterator

from nprcli.errors import NprError, shorten

_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*)://")
LOCAL_SCHEMES = ("file", "local")
# scheme -> (package, npr extra that installs it)
BACKENDS = {"s3": ("s3fs", "s3"), "s3a": ("s3fs", "s3"), "gs": ("gcsfs", "gcs"), "gcs": ("gcsfs", "gcs"),
            "az": ("adlfs", None), "abfs": ("adlfs", None), "abfss": ("adlfs", None),
            "sftp": ("paramiko", None), "ssh": ("paramiko", None), "http": ("aiohttp", None),
            "https": ("aiohttp", None)}
# an object appears whole or not at all with one put: no temporary name needed
OBJECT_STORES = ("s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "memory")
RETRY_ATTEMPTS = 3
RETRY_BACKOFF = 0.2          # seconds before the 2nd attempt, doubled before each next one
PERMANENT = (FileNotFoundError, FileExistsError, PermissionError, IsADirectoryError, NotADirectoryError)
TRANSIENT = (OSError, ConnectionError, TimeoutError, asyncio.TimeoutError)


# ---------------------------------------------------------------- names ---

def scheme(path: str) -> str | None:
    m = _SCHEME.match(str(path))
    return m.group(1).lower() if m else None


def is_url(path) -> bool:
    """A URL that goes through fsspec (``file://`` does not: see :func:`localize`)."""
    s = scheme(str(path))
    return s is not None and s not in LOCAL_SCHEMES


def localize(path: str) -> str:
    """``file:///a/b`` -> ``/a/b`` (``file://a/b`` -> ``a/b``); anything else unchanged."""
    s = scheme(path)
    return path[len(s) + 3:] if s in LOCAL_SCHEMES else path


def _split(url: str) -> tuple[str, str]:
    """``s3://bucket/a/b`` -> (``s3://``, ``bucket/a/b``)."""
    m = _SCHEME.match(url)
    return url[:m.end()], url[m.end():]


def normalize(url: str) -> str:
    """``memory://b/in/../x.obj`` -> ``memory://b/x.obj`` (the scheme's ``//`` kept)."""
    head, rest = _split(url)
    rest = posixpath.normpath(rest) if rest else rest
    return head + ("" if rest == "." else rest)


def join(base: str, name: str) -> str:
    """``name`` (with ``/`` for subfolders) inside the folder ``base``, a local path or a URL."""
    if not is_url(base):
        return os.path.join(base, name)
    return base.rstrip("/") + "/" + name if not base.endswith("://") else base + name


def key(path: str) -> str:
    """What two paths that name one file have in common (for collisions)."""
    return normalize(path) if is_url(path) else os.path.normcase(os.path.abspath(path))


def inside(root_key: str, path_key: str) -> bool:
    """``path_key`` (of :func:`key`) is ``root_key`` or below it."""
    if not is_url(root_key):
        return os.path.commonpath([root_key, path_key]) == root_key
    return path_key == root_key or path_key.startswith(root_key.rstrip("/") + "/")


def basename(path: str) -> str:
    return posixpath.basename(_split(path)[1]) if is_url(path) else os.path.basename(path)


def parent_name(path: str) -> str:
    """The name of the folder ``path`` is in (local paths made absolute first)."""
    if is_url(path):
        return posixpath.basename(posixpath.dirname(_split(path)[1]))
    return os.path.basename(os.path.dirname(os.path.abspath(path)))


# ----------------------------------------------------------- filesystems ---

def _install_hint(s: str) -> str:
    package, extra = BACKENDS.get(s, (None, None))
    if package is None:
        return ""
    return f"{s}:// needs the {package} package: pip install " + (f"'npr[{extra}]'" if extra else package)


def filesystem(url: str):
    """(fsspec filesystem, path inside it) for ``url``; NprError naming the package to install
    when fsspec or the scheme's backend is missing, or the scheme is unknown."""
    try:
        from fsspec.core import url_to_fs
    except ImportError:
        raise NprError(f"{url}: URLs need the fsspec package: pip install 'npr[storage]'") from None
    s = scheme(url)
    try:
        return url_to_fs(url)
    except ImportError as exc:
        hint = _install_hint(s) or shorten(exc, 100)
        raise NprError(f"{url}: {hint}") from None
    except ValueError as exc:
        if "not known" in str(exc).lower():
            raise NprError(f"{url}: unknown URL scheme '{s}://'") from None
        raise NprError(f"{url}: bad URL ({shorten(exc, 100)})") from None
    except Exception as exc:  # a backend that fails to set up (bad options, no credentials file, ...)
        raise NprError(f"{url}: cannot open the {s}:// filesystem ({why(exc)})") from None


def in_process_only(url: str) -> bool:
    """The filesystem behind ``url`` lives in this process's memory: other processes (worker
    pools, Dask workers) would not see what it holds."""
    from fsspec.implementations.memory import MemoryFileSystem

    return isinstance(filesystem(url)[0], MemoryFileSystem)


def why(exc: BaseException) -> str:
    """An exception as a few words for an error line."""
    text = getattr(exc, "strerror", None) or shorten(exc, 100)
    return text or type(exc).__name__


def retry(call: Callable, *args, **kwargs):
    """``call(*args, **kwargs)``, tried up to RETRY_ATTEMPTS times while it fails with a
    transient error (TRANSIENT but not PERMANENT); the last error is raised."""
    for attempt in range(RETRY_ATTEMPTS):
        try:
            return call(*args, **kwargs)
        except PERMANENT:
            raise
        except TRANSIENT:
            if attempt == RETRY_ATTEMPTS - 1:
                raise
            time.sleep(RETRY_BACKOFF * 2 ** attempt)


# ---------------------------------------------------------------- inputs ---

def _url_of(fs, head: str, path: str) -> str:
    """A path as fsspec lists it, as a URL again (``memory://b/x.obj``, not ``memory:///b/x.obj``)."""
    short = head + path.lstrip("/")
    return short if fs._strip_protocol(short) == path else fs.unstrip_protocol(path)


def expand_url(pattern: str, is_mesh: Callable[[str], bool]) -> list[str]:
    """A URL naming an object, a folder (searched recursively, mesh files only, hidden ones
    skipped) or a glob -> the URLs of its files. NprError when nothing is there."""
    fs, path = filesystem(pattern)
    head = _split(pattern)[0]

    def meshes(found, base: str) -> list[str]:
        out = []
        for p in found:
            rel = p[len(base):] if p.startswith(base) else posixpath.basename(p)
            if is_mesh(p) and not any(part.startswith(".") for part in rel.split("/") if part):
                out.append(_url_of(fs, head, p))
        return out

    try:
        if set("*?[") & set(path):
            matches = retry(fs.glob, path)
            if not matches:
                raise NprError(f"{pattern}: matches no files")
            found = []
            for m in sorted(matches):
                if retry(fs.isdir, m):
                    found += meshes(retry(fs.find, m), m)
                elif is_mesh(m):
                    found.append(_url_of(fs, head, m))
            return found
        if retry(fs.isfile, path):
            return [pattern]
        if retry(fs.isdir, path):
            return meshes(retry(fs.find, path), path.rstrip("/") + "/")
    except NprError:
        raise
    except Exception as exc:  # no credentials, no such bucket, a listing that failed
        raise NprError(f"{pattern}: cannot list ({why(exc)})") from None
    raise NprError(f"{pattern}: no such file or folder")


def read_bytes(url: str) -> bytes:
    """The whole object (OSError as the backend raises it, after retries)."""
    fs, path = filesystem(url)
    return retry(fs.cat_file, path)


@contextlib.contextmanager
def fetched(path: str) -> Iterator[str]:
    """A local file with ``path``'s bytes and name: ``path`` itself when local, else a copy in
    a temporary folder removed afterwards."""
    if not is_url(path):
        yield path
        return
    fs, remote = filesystem(path)
    folder = tempfile.mkdtemp(prefix="npr-in-")
    try:
        local = os.path.join(folder, basename(path) or "input")
        try:
            retry(fs.get_file, remote, local)
        except FileNotFoundError:
            raise NprError(f"{path}: no such file") from None
        except IsADirectoryError:
            raise NprError(f"{path}: is a folder, not a mesh file") from None
        except Exception as exc:
            raise NprError(f"{path}: cannot read ({why(exc)})") from None
        yield local
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# --------------------------------------------------------------- outputs ---

def put_bytes(url: str, data: bytes) -> None:
    """Write ``data`` to ``url`` so that no reader ever sees part of it: one put on an object
    store, else a temporary name moved over the target. NprError after retries."""
    fs, path = filesystem(url)
    tmp = None
    try:
        if scheme(url) in OBJECT_STORES:
            retry(fs.pipe_file, path, data)
            return
        parent = posixpath.dirname(path)
        if parent:
            retry(fs.makedirs, parent, exist_ok=True)
        tmp = posixpath.join(parent, f".{posixpath.basename(path)}.{uuid.uuid4().hex[:12]}.tmp")
        retry(fs.pipe_file, tmp, data)
        retry(fs.mv, tmp, path)
        tmp = None
    except Exception as exc:
        raise NprError(f"{url}: cannot write output ({why(exc)})") from None
    finally:
        if tmp is not None:
            with contextlib.suppress(Exception):
                fs.rm(tmp)


class RemoteOutputSet:
    """:class:`nprcli.output.atomic.OutputSet`'s interface for URL targets.

    The renderer checks and names local paths, so each URL gets a stand-in path in a temporary
    folder (:meth:`stand_in`, same file name); what is added for a stand-in, or for a URL, is
    held in memory, and :meth:`commit` writes every member with :func:`put_bytes`, in the order
    added (an output before its record, so a record never vouches for an output not yet
    written)."""

    def __init__(self, urls: list[str]) -> None:
        self._folder = tempfile.mkdtemp(prefix="npr-out-")
        self._url = {}
        for i, url in enumerate(urls):
            os.mkdir(os.path.join(self._folder, str(i)))
            self._url[os.path.join(self._folder, str(i), basename(url) or "output")] = url
        self._staged: dict[str, tuple[bytes, str]] = {}

    def stand_in(self, url: str) -> str:
        return next(local for local, u in self._url.items() if u == url)

    def names(self) -> dict[str, str]:
        """{stand-in path: URL}."""
        return dict(self._url)

    def add(self, path, data: bytes) -> str:
        url = self._url.get(str(path), str(path))
        if url in self._staged:
            raise NprError(f"{url}: the same output is written twice")
        digest = hashlib.sha256(data).hexdigest()
        self._staged[url] = (bytes(data), digest)
        return digest

    def digests(self) -> dict[str, str]:
        return {url: d for url, (_, d) in self._staged.items()}

    def commit(self) -> None:
        while self._staged:
            url = next(iter(self._staged))
            put_bytes(url, self._staged[url][0])
            del self._staged[url]

    def discard(self) -> None:
        self._staged.clear()

    def __enter__(self) -> RemoteOutputSet:
        return self

    def __exit__(self, *exc) -> None:
        self.discard()
        shutil.rmtree(self._folder, ignore_errors=True)
