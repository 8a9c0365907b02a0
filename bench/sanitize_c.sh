#!/usr/bin/env bash
# The C twins (planners/_coverage.c, _cells.c) under AddressSanitizer and UBSan.
#
# Copies the source tree to a temporary folder, builds the two extensions there with
# -fsanitize=address,undefined, and runs the tests that compare them with their Python versions
# (pytest -m c_parts tests/planners) against that copy. The normal build in the tree is not
# touched. Python itself is not instrumented, so libasan is preloaded. Exits non-zero on any
# sanitizer report (in pytest or in a process it starts) or any failed test.
#
# Usage: bench/sanitize_c.sh [PYTHON] [-- PYTEST ARGS...]
#   PYTHON      the interpreter with the project's test extra (default: .venv/bin/python)
#   PYTEST ARGS instead of the default selection: -m c_parts tests/planners
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

python=.venv/bin/python
if [[ $# -gt 0 && $1 != -- ]]; then python=$1; shift; fi
if [[ $# -gt 0 && $1 == -- ]]; then shift; fi
selection=("$@")
[[ ${#selection[@]} -gt 0 ]] || selection=(-m c_parts tests/planners)

die() { echo "sanitize_c.sh: error: $*" >&2; exit 2; }
[[ -x $python ]] || die "$python: no such interpreter (make the venv: python3 -m venv .venv && .venv/bin/pip install -e '.[test]')"
cc=${CC:-gcc}
command -v "$cc" >/dev/null || die "$cc: no C compiler on PATH (the sanitizers need gcc or clang)"
libasan=$("$cc" -print-file-name=libasan.so)
[[ $libasan == /* && -e $libasan ]] || die "$cc has no libasan.so (install libasan for $cc)"

work=$(mktemp -d "${TMPDIR:-/tmp}/cuppe-sanitize.XXXXXX")
trap 'rm -rf "$work"' EXIT
# The tracked files as they are in the working tree (edits included), without any build.
git ls-files -z --cached --others --exclude-standard | while IFS= read -r -d '' f; do
    [[ -e $f && $f != *.so ]] && printf '%s\0' "$f"
done | tar --null -T - -cf - | tar -xf - -C "$work"

flags="-fsanitize=address,undefined -fno-omit-frame-pointer -g"
(cd "$work" && CC=$cc CFLAGS="$flags" LDFLAGS="-fsanitize=address,undefined" \
    "$root/$python" setup.py -q build_ext --inplace >"$work/build.log" 2>&1) \
    || { cat "$work/build.log" >&2; die "the sanitized build failed"; }
for name in _coverage _cells; do
    ls "$work"/planners/"$name".*.so >/dev/null 2>&1 || { cat "$work/build.log" >&2; die "planners/$name.c was not built"; }
done

reports="$work/reports"
mkdir "$reports"
export LD_PRELOAD=$libasan
export ASAN_OPTIONS="detect_leaks=0:log_path=$reports/asan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$reports/ubsan"
unset CUPPE_PURE_PYTHON
status=0
(
    cd "$work"
    # The copy's instrumented modules, not the tree's: say where they come from, or stop.
    "$root/$python" - <<'EOF'
import os
from planners import _cells, _coverage, _native
here = os.getcwd()
for m in (_coverage, _cells):
    assert m.__file__.startswith(here + os.sep), f"{m.__name__} from {m.__file__}, not the sanitized build in {here}"
assert _native.ENABLED, "the C parts are not enabled"
EOF
    # --capture=sys: pytest leaves file descriptor 2 alone, so that a report written there by a
    # test that the sanitizer then stops is not lost with pytest's captured output.
    "$root/$python" -m pytest -q -p no:cacheprovider --capture=sys "${selection[@]}"
) >"$work/pytest.log" 2>&1 || status=$?
cat "$work/pytest.log"

found=0
if grep -q -E "ERROR: AddressSanitizer|runtime error:" "$work/pytest.log"; then found=1; fi
for r in "$reports"/*; do
    [[ -e $r ]] || continue
    found=1
    echo "--- sanitizer report $(basename "$r"):" >&2
    cat "$r" >&2
done
if [[ $found -ne 0 ]]; then
    echo "sanitize_c.sh: the sanitizers reported an error (above)" >&2
    exit 1
fi
if [[ $status -ne 0 ]]; then
    echo "sanitize_c.sh: the tests failed under the sanitizers (exit status $status)" >&2
    exit "$status"
fi
echo "sanitize_c.sh: no sanitizer report; the C twin tests pass under ASan and UBSan"
