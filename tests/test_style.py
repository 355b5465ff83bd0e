"""Style files: loading, validation messages with line/col, JSON Schema export."""

import dataclasses
import json
import re

import pytest

from nprcli.errors import NprError, StyleError
from nprcli.style import schema as st
from nprcli.style.schema import (
    BUNDLED_DIR,
    LineSet,
    Style,
    bundled_names,
    json_schema,
    load_style,
    parse_style,
    resolve_style_path,
    style_hash,
    style_to_dict,
)
from nprcli.style.yaml_marks import format_path, load_marked

EXPECTED_BUNDLED = {"default", "pencil", "ink", "technical", "sketchy", "plotter", "fade"}


def error_of(text, filename="s.yaml") -> str:
    with pytest.raises(StyleError) as info:
        parse_style(text, filename)
    return str(info.value)


# ------------------------------------------------------------------ bundled ---

def test_bundled_names():
    assert EXPECTED_BUNDLED <= set(bundled_names())
    assert bundled_names() == sorted(bundled_names())
    assert (BUNDLED_DIR / "default.yaml").is_file()


@pytest.mark.parametrize("name", sorted(EXPECTED_BUNDLED))
def test_bundled_style_loads(name):
    text = (BUNDLED_DIR / f"{name}.yaml").read_text()
    assert text.startswith("#"), "bundled styles start with a comment header"
    s = load_style(name)
    assert isinstance(s, Style) and s.name == name
    assert s.line_sets and all(isinstance(ls, LineSet) and ls.name for ls in s.line_sets)


def test_bundled_contents():
    pencil = load_style("pencil").line_sets[0]
    assert pencil.pressure.shape == "taper" and pencil.lighting.mode == "brightness"
    assert (pencil.jitter.thickness, pencil.jitter.amplitude, pencil.jitter.wavelength) == (0.15, 0.4, 30.0)
    ink = load_style("ink").line_sets[0]
    assert (ink.thickness, ink.lighting.mode, ink.lighting.lit, ink.lighting.unlit) == (1.8, "thickness", 0.4, 2.2)
    vis, hid = load_style("technical").line_sets
    assert (vis.thickness, vis.select.visibility, hid.select.visibility) == (1.2, "visible", "hidden")
    assert (hid.color, hid.thickness, hid.dash.dash, hid.dash.gap) == ("#808080", 0.7, 5.0, 3.0)
    sk = load_style("sketchy").line_sets[0]
    assert (sk.jitter.amplitude, sk.jitter.wavelength, sk.jitter.overdraw, sk.jitter.thickness) == (2.2, 45, 3, 0.3)
    assert (sk.color, sk.thickness, sk.alpha) == ("#333333", 0.9, 0.8)
    pl = load_style("plotter")
    assert pl.plotter.enabled and pl.plotter.pen_width == 0.35
    assert [ls.pen for ls in pl.line_sets] == [1, 2] and pl.line_sets[1].select.types == ["crease"]
    fade = load_style("fade").line_sets[0].distance
    assert fade.thickness == (1.6, 0.3) and fade.brightness == (0.0, 0.75)
    d = load_style("default").line_sets[0]
    assert (d.color, d.thickness, d.select.visibility) == ("#000000", 1.5, "visible")


# ----------------------------------------------------------------- defaults ---

def test_empty_mapping_gives_defaults():
    s = parse_style("{}", "mine.yaml")
    assert dataclasses.replace(s, name="default") == Style()
    assert s.name == "mine"  # name defaults to the file stem
    ls = s.line_sets[0]
    assert len(s.line_sets) == 1 and ls.name == "set0"
    assert ls.select.types == ["contour", "boundary", "crease", "silhouette"]
    assert (ls.thickness, ls.cap, ls.pressure, s.page.margin, s.seed) == (1.5, "round", None, 0.05, None)


def test_load_none_is_the_bundled_default():
    """No style and --style default are one style (one drawing, one hash); the bundled default
    differs from Style() only in names."""
    st = load_style(None)
    assert st == load_style("default")
    assert [ls.name for ls in st.line_sets] == ["visible"]
    assert st.line_sets[0].thickness == Style().line_sets[0].thickness


def test_int_accepted_as_float_and_nested_defaults():
    s = parse_style("line_sets:\n  - thickness: 2\n    pressure: {}\n  - {}\n", "x.yaml")
    assert s.line_sets[0].thickness == 2.0 and isinstance(s.line_sets[0].thickness, float)
    assert s.line_sets[0].pressure == st.Pressure()
    assert [ls.name for ls in s.line_sets] == ["set0", "set1"]


def test_colour_normalised_and_exponent_number():
    s = parse_style("page: {background: null}\nline_sets: [{color: '#AbC', thickness: 1e0}]", "x.yaml")
    assert s.page.background is None
    assert s.line_sets[0].color == "#aabbcc" and s.line_sets[0].thickness == 1.0
    assert st.color_rgb("white") == (1.0, 1.0, 1.0)


# ------------------------------------------------------------------- errors ---

def test_empty_file_errors():
    for text in ("", "# only a comment\n"):
        msg = error_of(text, "e.yaml")
        assert msg.startswith("e.yaml:1:1: ") and "empty" in msg


def test_top_level_not_mapping():
    assert error_of("- a\n- b\n") == "s.yaml:1:1: <root>: expected a mapping, got a list"


def test_misspelled_key_line_col():
    text = ("# pencil\n"
            "name: p\n"
            "line_sets:\n"
            "  - name: a\n"
            "    color: black\n"
            "  - name: b\n"
            "    thicknes: 2\n")
    msg = error_of(text, "pencil.yaml")
    assert msg == "pencil.yaml:7:5: line_sets[1].thicknes: unknown key (did you mean 'thickness'?)"
    msg = error_of("line_sets: [{name: a, thicknes: 2}]\n", "pencil.yaml")
    assert ":1:23: line_sets[0].thicknes: unknown key (did you mean 'thickness'?)" in msg


def test_unknown_top_level_key_without_suggestion():
    assert error_of("zzzz: 1\n") == "s.yaml:1:1: zzzz: unknown key"


def test_string_where_number_belongs():
    msg = error_of("line_sets:\n  - thickness: abc\n")
    assert msg == "s.yaml:2:16: line_sets[0].thickness: expected a number, got string 'abc'"


def test_bool_is_not_a_number():
    msg = error_of("page:\n  margin: true\n")
    assert msg == "s.yaml:2:11: page.margin: expected a number, got boolean true"
    assert "expected an integer, got number 2.5" in error_of("line_sets: [{pen: 2.5}]")


def test_negative_thickness():
    msg = error_of("line_sets:\n  - thickness: -1\n")
    assert msg == "s.yaml:2:16: line_sets[0].thickness: must be >= 0, got -1"


def test_range_messages():
    assert "page.margin: must be <= 0.45, got 0.5" in error_of("page: {margin: 0.5}")
    assert "page.dpi: must be > 0, got 0" in error_of("page: {dpi: 0}")
    assert "line_sets[0].dash.gap: must be >= 0.1, got 0" in error_of("line_sets: [{dash: {gap: 0}}]")
    assert "line_sets[0].thickness: must be <= 1000, got 5000" in error_of("line_sets: [{thickness: 5000}]")
    assert "line_sets[0].lighting.direction[0]: must be between -1e+150 and 1e+150, got 1e+300" in error_of(
        "line_sets: [{lighting: {direction: [1.0e+300, 0, 1]}}]")
    assert "line_sets[0].jitter.overdraw: must be <= 8, got 9" in error_of("line_sets: [{jitter: {overdraw: 9}}]")


def test_bad_enum_with_suggestion():
    msg = error_of("line_sets:\n  - cap: rund\n")
    assert msg.startswith("s.yaml:2:10: line_sets[0].cap: unknown value 'rund'")
    assert msg.endswith("(did you mean 'round'?)")
    msg = error_of("line_sets: [{select: {types: [contour, silhuette]}}]")
    assert "line_sets[0].select.types[1]: unknown value 'silhuette'" in msg
    assert "did you mean 'silhouette'?" in msg


def test_bad_colour():
    msg = error_of("page:\n  background: '#12345'\n")
    assert msg.startswith("s.yaml:2:15: page.background: bad colour '#12345'")
    assert "did you mean 'black'" in error_of("line_sets: [{color: blak}]")


def test_wrong_list_length_and_type():
    msg = error_of("line_sets:\n  - distance:\n      thickness: [1, 2, 3]\n")
    assert msg == "s.yaml:3:18: line_sets[0].distance.thickness: expected a list of 2 items, got 3"
    assert "page.size: expected a list, got integer 5" in error_of("page: {size: 5}")
    assert "line_sets: expected at least 1 item(s), got 0" in error_of("line_sets: []")


def test_cross_field_checks():
    assert "line_sets[0].select.qi[1]: must be >= qi[0] (2), got 1" in error_of("line_sets: [{select: {qi: [2, 1]}}]")
    assert "line_sets[0].lighting.direction: must not be all zero" in error_of(
        "line_sets: [{lighting: {direction: [0, 0, 0]}}]")
    assert "needs 'points'" in error_of("line_sets: [{pressure: {shape: custom}}]")
    assert "sorted by u" in error_of("line_sets: [{pressure: {shape: custom, points: [[0.5, 1], [0.2, 1]]}}]")
    ok = parse_style("line_sets: [{pressure: {shape: custom, points: [[0, 1], [1, 0.5]]}}]", "x.yaml")
    assert ok.line_sets[0].pressure.points == [(0.0, 1.0), (1.0, 0.5)]
    assert "duplicate line set name 'a'" in error_of("line_sets: [{name: a}, {name: a}]")


def test_first_error_in_document_order():
    msg = error_of("page: {margin: -1}\nline_sets: [{thicknes: 1}]\n")
    assert msg.startswith("s.yaml:1:16: page.margin:")


def test_yaml_syntax_error_reports_line():
    msg = error_of("name: x\nline_sets:\n  - thickness: [1, 2\n")
    assert re.match(r"s\.yaml:\d+:\d+: <yaml>: ", msg)
    msg = error_of("name: x\n  bad: indent\n")
    assert msg.startswith("s.yaml:2:")


def test_duplicate_key():
    assert error_of("name: a\nname: b\n") == "s.yaml:2:1: name: duplicate key"


def test_style_error_is_npr_error():
    assert issubclass(StyleError, NprError)


# -------------------------------------------------------------- yaml_marks ---

def test_load_marked_positions():
    doc = load_marked("a:\n  b: [1, {c: 2}]\n", "f.yaml")
    assert doc.data == {"a": {"b": [1, {"c": 2}]}}
    assert doc.keys[("a", "b")] == (2, 3)
    assert doc.values[("a", "b", 1, "c")] == (2, 14)
    assert doc.locate(("a", "b", 5)) == (2, 6)  # falls back to the nearest ancestor
    assert format_path(("line_sets", 1, "thickness")) == "line_sets[1].thickness"


# ------------------------------------------------------------- resolution ---

def test_resolve_names_and_paths(tmp_path):
    assert resolve_style_path("pencil") == BUNDLED_DIR / "pencil.yaml"
    f = tmp_path / "mine.yaml"
    f.write_text("line_sets: [{thickness: 3}]\n")
    assert resolve_style_path(str(f)) == f
    assert load_style(str(f)).line_sets[0].thickness == 3.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("line_sets:\n  - thickness: -2\n")
    with pytest.raises(StyleError, match=re.escape(f"{bad}:2:16: line_sets[0].thickness: must be >= 0, got -2")):
        load_style(str(bad))


def test_resolve_unknown_with_did_you_mean(tmp_path):
    with pytest.raises(StyleError) as info:
        resolve_style_path("pencl")
    msg = str(info.value)
    assert msg.startswith("pencl: no such style file or bundled style (bundled: ")
    assert ", ".join(bundled_names()) in msg and msg.endswith("(did you mean 'pencil'?)")
    with pytest.raises(StyleError, match="no such style file"):
        resolve_style_path(str(tmp_path / "nope.yaml"))


# ----------------------------------------------------------- dict and hash ---

def test_style_to_dict_roundtrip():
    for name in bundled_names():
        s = load_style(name)
        d = style_to_dict(s)
        json.dumps(d)
        assert parse_style(json.dumps(d), f"{name}.yaml") == s


def test_style_hash():
    a, b = load_style("pencil"), load_style("ink")
    assert len(style_hash(a)) == 12 and re.fullmatch(r"[0-9a-f]{12}", a.digest)
    assert style_hash(a) == style_hash(load_style("pencil")) != style_hash(b)


# ------------------------------------------------------------- JSON Schema ---

def _all_classes():
    seen, todo = {}, [Style]
    while todo:
        cls = todo.pop()
        if cls.__name__ in seen:
            continue
        seen[cls.__name__] = cls
        for f in dataclasses.fields(cls):
            spec = st.spec_of(f)
            for s in (spec, spec.items if isinstance(spec.items, st.Spec) else None):
                if s is not None and s.cls is not None:
                    todo.append(s.cls)
    return seen


def test_json_schema_structure():
    schema = json.loads(json.dumps(json_schema()))
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    classes = _all_classes()
    assert set(schema["$defs"]) == set(classes) - {"Style"}
    for name, cls in classes.items():
        node = schema if name == "Style" else schema["$defs"][name]
        assert node["additionalProperties"] is False and node["type"] == "object"
        assert set(node["properties"]) == {f.name for f in dataclasses.fields(cls)}
        for prop in node["properties"].values():
            assert prop["description"] and "default" in prop
    ls = schema["$defs"]["LineSet"]["properties"]
    assert ls["thickness"] == {"type": "number", "minimum": 0, "maximum": 1000.0,
                               "description": ls["thickness"]["description"], "default": 1.5}
    assert ls["cap"]["enum"] == ["round", "butt", "square"]
    assert ls["pressure"]["anyOf"][0] == {"$ref": "#/$defs/Pressure"}
    assert schema["$defs"]["Dash"]["properties"]["gap"]["minimum"] == 0.1


def _validate(value, schema, root, path="$"):
    """A tiny JSON Schema subset checker (the keywords json_schema() emits)."""
    if "$ref" in schema:
        _validate(value, root["$defs"][schema["$ref"].rsplit("/", 1)[1]], root, path)
    if "anyOf" in schema:
        errors = []
        for sub in schema["anyOf"]:
            try:
                _validate(value, sub, root, path)
                break
            except AssertionError as e:
                errors.append(e)
        else:
            raise AssertionError(f"{path}: no anyOf branch matched: {errors}")
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        checks = {"null": value is None, "boolean": isinstance(value, bool), "string": isinstance(value, str),
                  "integer": isinstance(value, int) and not isinstance(value, bool),
                  "number": isinstance(value, (int, float)) and not isinstance(value, bool),
                  "array": isinstance(value, list), "object": isinstance(value, dict)}
        assert any(checks[t] for t in types), f"{path}: {value!r} is not {types}"
    if value is None:
        return
    if "enum" in schema:
        assert value in schema["enum"], path
    if "pattern" in schema:
        assert re.search(schema["pattern"], value), path
    for key, ok in (("minimum", lambda v, m: v >= m), ("maximum", lambda v, m: v <= m),
                    ("exclusiveMinimum", lambda v, m: v > m)):
        if key in schema:
            assert ok(value, schema[key]), f"{path}: {value} violates {key} {schema[key]}"
    if isinstance(value, list):
        assert len(value) >= schema.get("minItems", 0) and len(value) <= schema.get("maxItems", 10 ** 9), path
        prefix = schema.get("prefixItems", [])
        for i, item in enumerate(value):
            sub = prefix[i] if i < len(prefix) else schema.get("items", True)
            assert sub is not False, f"{path}[{i}]: extra item"
            if isinstance(sub, dict):
                _validate(item, sub, root, f"{path}[{i}]")
    if isinstance(value, dict) and "properties" in schema:
        for k, v in value.items():
            assert k in schema["properties"] or schema.get("additionalProperties", True) is not False, \
                f"{path}.{k}: additional property"
            _validate(v, schema["properties"][k], root, f"{path}.{k}")


def test_bundled_styles_validate_against_schema():
    import yaml
    schema = json_schema()
    try:
        import jsonschema
    except ImportError:
        jsonschema = None
    for name in bundled_names():
        data = yaml.safe_load((BUNDLED_DIR / f"{name}.yaml").read_text())
        _validate(data, schema, schema)
        _validate(style_to_dict(load_style(name)), schema, schema)
        if jsonschema is not None:
            jsonschema.validate(data, schema)
    with pytest.raises(AssertionError):
        _validate({"line_sets": [{"thicknes": 1}]}, schema, schema)
    with pytest.raises(AssertionError):
        _validate({"line_sets": [{"cap": "rund"}]}, schema, schema)
