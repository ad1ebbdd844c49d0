#!/usr/bin/env bash
# pip install . from a copy of the checkout into a virtual environment, offline (no index, no build
# isolation: Debian's setuptools), then the module imports there, finds the template installed with
# it, and reconstitutes. With BUILD_DIR, setup.py builds only the module in that existing build folder;
# without, it configures and builds the libraries and the module from nothing.
#   pip_install_test.sh SOURCE_DIR DATA_DIR PYTHON [BUILD_DIR]
# The scans are read from SKINBANK_DATA when it is set (as every test reads them), else DATA_DIR.
set -euo pipefail
source=$1 data=${SKINBANK_DATA:-$2} python=$3 build=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() {
  echo "pip_install_test: $*" >&2
  exit 1
}

# The checkout's tracked files (what a fresh clone holds), so that nothing is written into it.
mkdir "$work/src"
if git -C "$source" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$source" && git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t "$work/src")
else
  cp -r "$source/." "$work/src"
fi
for f in setup.py pyproject.toml; do [[ -e $work/src/$f ]] || fail "$f is missing"; done

# numpy (and pip itself) from the system's site-packages.
"$python" -m venv --system-site-packages --without-pip "$work/env"
env=$work/env/bin/python
args=(--no-build-isolation --no-index --no-deps --quiet)
SKINBANK_BUILD_DIR=$build SKINBANK_DATA=$data "$env" -m pip install "${args[@]}" "$work/src" >"$work/pip.log" 2>&1 ||
  { cat "$work/pip.log" >&2; fail "pip install failed (above)"; }

"$env" -m pip show --files skinbank >"$work/files.txt"
grep -q 'skinbank.*\.so$' "$work/files.txt" || fail "pip installed no module: $(cat "$work/files.txt")"
grep -q 'share/skinbank/canonical_face_model.obj$' "$work/files.txt" || fail "pip installed no template"

cd "$work"
env -u PYTHONPATH -u SKINBANK_DATA "LD_PRELOAD=${SKINBANK_ASAN_RUNTIME:-}" "$env" -c "
import sys, skinbank
assert skinbank.__file__.startswith('$work/env/lib/'), skinbank.__file__
t = str(skinbank.find_template())
assert t == '$work/env/share/skinbank/canonical_face_model.obj', t
base, faces = skinbank.fit('$data/facefuns/f26.ply')
assert base.shape[1] == 3 and len(faces) > 1000, (base.shape, faces.shape)
"
echo "pip_install_test: ok"
