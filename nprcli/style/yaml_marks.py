"""Load YAML into plain Python data while remembering where everything was.

``load_marked`` composes the document into PyYAML's node tree (every node has
a ``start_mark``) and converts it to dicts, lists and scalars, recording the
1-based (line, column) of every value and every mapping key, keyed by its key
path: a tuple of mapping keys and list indexes such as ``("line_sets", 1,
"thickness")``.  Syntax errors, duplicate keys and recursive aliases raise
``StyleError`` formatted ``FILE:LINE:COL: key.path: message``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import yaml

from nprcli.errors import StyleError

KeyPath = tuple  # of str (mapping keys) and int (list indexes)

# PyYAML follows YAML 1.1, where a plain "1e3" is a string; accept it as a number.
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def format_path(path: KeyPath) -> str:
    """``("line_sets", 1, "thickness")`` -> ``"line_sets[1].thickness"``; ``()`` -> ``"<root>"``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<root>"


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


def load_marked(text: str, filename: str) -> Marked:
    """Parse one YAML document (safe loader) into a :class:`Marked`.

    An empty document (or one holding only comments) gives ``data=None``.
    """
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as e:
        _raise_yaml(e, filename)
    except yaml.YAMLError as e:  # e.g. reader errors without a mark
        raise StyleError(f"{filename}:1:1: <yaml>: {e}") from None
    doc = Marked(None)
    if root is None:
        return doc
    constructor = yaml.SafeLoader("")
    try:
        doc.data = _convert(root, (), doc, constructor, filename, set())
    except yaml.MarkedYAMLError as e:  # unknown tags, bad timestamps, ...
        _raise_yaml(e, filename)
    return doc


def _raise_yaml(e: yaml.MarkedYAMLError, filename: str):
    mark = e.problem_mark or e.context_mark
    line, col = _pos(mark) if mark else (1, 1)
    problem = e.problem or e.context or "invalid YAML"
    raise StyleError(f"{filename}:{line}:{col}: <yaml>: {problem}") from None


def _convert(node, path, doc: Marked, constructor, filename, active: set):
    doc.values[path] = _pos(node.start_mark)
    if isinstance(node, yaml.ScalarNode):
        value = constructor.construct_object(node)
        if isinstance(value, str) and node.style is None and _EXP_FLOAT.match(value):
            value = float(value)
        return value
    if id(node) in active:
        line, col = doc.values[path]
        raise StyleError(f"{filename}:{line}:{col}: {format_path(path)}: recursive alias")
    active.add(id(node))
    try:
        if isinstance(node, yaml.SequenceNode):
            return [_convert(n, path + (i,), doc, constructor, filename, active)
                    for i, n in enumerate(node.value)]
        out = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                line, col = _pos(key_node.start_mark)
                raise StyleError(f"{filename}:{line}:{col}: {format_path(path)}: "
                                 "mapping keys must be plain scalars")
            key = constructor.construct_object(key_node)
            sub = path + (key,)
            if key in out:
                line, col = _pos(key_node.start_mark)
                raise StyleError(f"{filename}:{line}:{col}: {format_path(sub)}: duplicate key")
            doc.keys[sub] = _pos(key_node.start_mark)
            out[key] = _convert(value_node, sub, doc, constructor, filename, active)
        return out
    finally:
        active.discard(id(node))
