#!/usr/bin/env bash
# The wheel as a user gets it: build it, install it with its dependencies into a new venv, and
# run npr from a temporary folder, so that nothing can come from the checkout (the bundled
# styles must come from the wheel's nprcli/styles/). Called by `make test`.
# Usage: .ci/wheel_check.sh [PYTHON]   (a Python with pip; python3 by default)
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
py=${1:-python3}
case $py in */*) py=$(cd "$(dirname "$py")" && pwd)/$(basename "$py") ;; esac  # absolute: we cd below
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
passed=0 failed=0
check() {  # check DESCRIPTION COMMAND...: run COMMAND, count it, show its output if it fails
    if "${@:2}" >"$work/out" 2>&1; then passed=$((passed + 1))
    else failed=$((failed + 1)); echo "FAILED: $1"; sed 's/^/    /' "$work/out" | tail -n 20; fi
}

# Build from a copy: setuptools writes build/ and *.egg-info beside the sources it builds, and a
# stale build/ would put modules deleted since into the wheel.
mkdir src
cp -r "$root"/{pyproject.toml,README.md,LICENSE,nprcli,styles} src/
if ! "$py" -m pip wheel -q --no-deps -w dist ./src >build.log 2>&1; then
    cat build.log; echo "wheel check: 0 passed, 1 failed (the wheel did not build)"; exit 1
fi
wheel=$(ls dist/*.whl)

styles=$(cd "$root/styles" && ls -- *.yaml | sed 's/\.yaml$//' | sort)
check "the wheel holds every module, nprcli/py.typed, the licence and exactly the bundled styles" \
    "$py" - "$wheel" "$styles" <<'EOF'
import pathlib, sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
modules = (m.relative_to("src").as_posix() for m in pathlib.Path("src").glob("nprcli/**/*.py"))
missing = sorted(m for m in modules if m not in names)
assert not missing, f"not in the wheel (a package missing from pyproject.toml?): {missing}"
shipped = sorted(n[len("nprcli/styles/"):-len(".yaml")] for n in names
                 if n.startswith("nprcli/styles/") and n.endswith(".yaml"))
assert shipped == sys.argv[2].split(), f"styles in the wheel: {shipped}"
assert "nprcli/py.typed" in names, "no nprcli/py.typed"
assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), "no LICENSE"
EOF

"$py" -m venv venv
if ! venv/bin/python -m pip install -q "$wheel" >install.log 2>&1; then
    cat install.log; echo "wheel check: $passed passed, 1 failed (the wheel did not install)"; exit 1
fi
npr=venv/bin/npr

check "nprcli is imported from the wheel, without click" venv/bin/python -c "
import sys, nprcli
assert nprcli.__file__.startswith('$work/venv/'), nprcli.__file__
assert 'click' not in sys.modules, 'import nprcli imported click'"
check "npr style list lists every bundled style" \
    bash -c "diff <($npr style list | awk '{print \$1}' | sort) - <<<'$styles'"
cp "$root/samples/spot.obj" spot.obj
check "npr info" "$npr" info spot.obj
for style in $styles; do
    check "render with --style $style" "$npr" render spot.obj -o "$style.svg" --style "$style" --size 200x200
    check "$style.svg is an SVG" grep -q "<svg" "$style.svg"
done
check "render with --lines contour,suggestive" \
    "$npr" render spot.obj -o suggestive.svg --lines contour,suggestive --size 200x200
check "suggestive.svg is an SVG" grep -q "<svg" suggestive.svg

echo "wheel check: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
