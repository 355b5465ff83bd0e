"""Load YAML into plain Python data while remembering where everything was.

``load_marked`` composes the document into PyYAML's node tree (every node has
a ``start_mark``) and converts it to dicts, lists and scalars, recording the
1-based (line, column) of every value and every mapping key, keyed by its key
path: a tuple of mapping keys and list indexes such as ``("line_sets", 1,
"thickness")``.  Syntax errors, duplicate keys, recursive aliases, nesting deeper than
``MAX_DEPTH`` and aliases expanding to more than ``MAX_VALUES`` values (a "billion laughs")
raise ``StyleError`` formatted ``FILE:LINE:COL: key.path: message``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import yaml

from nprcli.errors import StyleError, excerpt, shorten

MAX_DEPTH = 64          # a style nests 4 levels; PyYAML's composer recurses once per level
MAX_VALUES = 100_000    # values after alias expansion; a style has a few hundred

KeyPath = tuple  # of str (mapping keys) and int (list indexes)

# PyYAML follows YAML 1.1, where a plain "1e3" is a string; accept it as a number.
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def format_path(path: KeyPath) -> str:
    """``("line_sets", 1, "thickness")`` -> ``"line_sets[1].thickness"``; ``()`` -> ``"<root>"``."""
    out = ""
    for part in path:
        name = part if isinstance(part, int) else _key_text(part)
        out += f"[{name}]" if isinstance(part, int) else (f".{name}" if out else name)
    return out or "<root>"


def _key_text(key) -> str:
    text = str(key)
    return text if len(text) <= 40 and text.isprintable() else excerpt(text, 40)


@dataclass
class Marked:
    """A loaded document: plain ``data`` plus 1-based (line, col) positions."""

    data: object
    values: dict = field(default_factory=dict)  # key path -> where the value starts
    keys: dict = field(default_factory=dict)  # key path -> where its mapping key starts

    def locate(self, path: KeyPath, key: bool = False) -> tuple[int, int]:
        """Position of the key (or value) at ``path``, else of its nearest ancestor."""
        path = tuple(path)
        if key and path in self.keys:
            return self.keys[path]
        while path not in self.values and path:
            path = path[:-1]
        return self.values.get(path, (1, 1))


def _pos(mark) -> tuple[int, int]:
    return (mark.line + 1, mark.column + 1)


class _DepthLimitedLoader(yaml.SafeLoader):
    """The safe loader, refusing documents nested deeper than MAX_DEPTH before its composer's
    recursion does."""

    depth = 0

    def compose_node(self, parent, index):
        if self.depth >= MAX_DEPTH and not self.check_event(yaml.ScalarEvent, yaml.AliasEvent):
            raise _TooDeep(self.peek_event().start_mark)
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


class _TooDeep(Exception):
    def __init__(self, mark):
        super().__init__("too deep")
        self.mark = mark


def load_marked(text: str, filename: str) -> Marked:
    """Parse one YAML document (safe loader) into a :class:`Marked`.

    An empty document (or one holding only comments) gives ``data=None``.
    """
    try:
        root = yaml.compose(text, Loader=_DepthLimitedLoader)
    except _TooDeep as e:
        line, col = _pos(e.mark)
        raise StyleError(f"{filename}:{line}:{col}: <yaml>: nested deeper than {MAX_DEPTH} levels") from None
    except yaml.MarkedYAMLError as e:
        _raise_yaml(e, filename)
    except yaml.YAMLError as e:  # e.g. reader errors without a mark
        raise StyleError(f"{filename}:1:1: <yaml>: {shorten(e) or type(e).__name__}") from None
    doc = Marked(None)
    if root is None:
        return doc
    walk = _Walk(doc, yaml.SafeLoader(""), filename)
    try:
        doc.data = walk.convert(root, ())
    except yaml.MarkedYAMLError as e:  # unknown tags, bad timestamps, ...
        _raise_yaml(e, filename)
    return doc


def _raise_yaml(e: yaml.MarkedYAMLError, filename: str):
    mark = e.problem_mark or e.context_mark
    line, col = _pos(mark) if mark else (1, 1)
    problem = e.problem or e.context or "invalid YAML"
    raise StyleError(f"{filename}:{line}:{col}: <yaml>: {shorten(problem)}") from None


@dataclass
class _Walk:
    """Converts a node tree, counting values so that aliases cannot expand without bound."""

    doc: Marked
    constructor: yaml.SafeLoader
    filename: str
    active: set = field(default_factory=set)   # ids of the collections being converted
    count: int = 0

    def fail(self, path, message, at=None):
        line, col = at or self.doc.values[path]
        raise StyleError(f"{self.filename}:{line}:{col}: {format_path(path)}: {message}")

    def convert(self, node, path):
        self.doc.values[path] = _pos(node.start_mark)
        self.count += 1
        if self.count > MAX_VALUES:
            self.fail(path, f"aliases expand to more than {MAX_VALUES} values")
        if len(path) > MAX_DEPTH:
            self.fail(path, f"aliases nest deeper than {MAX_DEPTH} levels")
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, path)
        if id(node) in self.active:
            self.fail(path, "recursive alias")
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return [self.convert(n, path + (i,)) for i, n in enumerate(node.value)]
            return self.mapping(node, path)
        finally:
            self.active.discard(id(node))

    def scalar(self, node, path):
        try:
            value = self.constructor.construct_object(node)
        except (ValueError, OverflowError, TypeError) as exc:  # '2001-13-45', !!int '0x', 5000 digits
            self.fail(path, f"bad {node.tag.rsplit(':', 1)[-1]} {excerpt(node.value)} ({shorten(exc, 80)})")
        if isinstance(value, str) and node.style is None and _EXP_FLOAT.match(value):
            value = float(value)
        return value

    def mapping(self, node, path):
        out = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self.fail(path, "mapping keys must be plain scalars", _pos(key_node.start_mark))
            key = self.scalar(key_node, path)
            sub = path + (key,)
            if key in out:
                self.fail(sub, "duplicate key", _pos(key_node.start_mark))
            self.doc.keys[sub] = _pos(key_node.start_mark)
            out[key] = self.convert(value_node, sub)
        return out
