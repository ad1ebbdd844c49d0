#!/usr/bin/env bash
# Installs the build into a fresh prefix, moves the prefix elsewhere, and checks that the moved
# installation works on its own: skinbank finds its template and skinbank-print relative to itself,
# the Python module imports from it, and a small CMake project builds against it with
# find_package(skinbank CONFIG) and runs.
#   install_test.sh BUILD_DIR CONSUMER_SOURCE_DIR DATA_DIR [PYTHON]
set -euo pipefail
build=$1 consumer=$2 data=$3 python=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
mv "$work/prefix" "$work/moved"
prefix=$work/moved
for f in bin/skinbank bin/skinbank-print share/skinbank/canonical_face_model.obj \
         share/skinbank/canonical_face_landmarks.csv include/skinbank/pipeline/reconstitute.h \
         include/skinbank/core/types.h lib/cmake/skinbank/skinbankConfig.cmake; do
  [[ -e $prefix/$f ]] || { echo "install_test: $f is not installed" >&2; exit 1; }
done
# The libraries' internals (their detail/ folders) are not part of the installed API.
if internals=$(find "$prefix/include" -type d -name detail | head -1) && [[ -n $internals ]]; then
  echo "install_test: an internal header is installed: $internals" >&2
  exit 1
fi
unset SKINBANK_DATA SKINBANK_TEMPLATE SKINBANK_TEMPLATE_LANDMARKS

# skinbank-print is found beside the moved skinbank.
"$prefix/bin/skinbank" print --help >/dev/null

# The moved installation's template is the one used: spoilt, it is what the error names.
"$prefix/bin/skinbank" add "$work/bank.h5" "$data/facefuns/f26.ply" --id f26 >/dev/null
cp "$prefix/share/skinbank/canonical_face_landmarks.csv" "$work/landmarks.csv"
echo "name,vertex" > "$prefix/share/skinbank/canonical_face_landmarks.csv"
if out=$("$prefix/bin/skinbank" fit "$data/facefuns/f26.ply" -o "$work/base.ply" 2>&1); then
  echo "install_test: fit succeeded with a spoilt installed template" >&2; exit 1
fi
grep -q "$prefix/share/skinbank/canonical_face_landmarks.csv" <<<"$out" ||
  { echo "install_test: the error does not name the installed template: $out" >&2; exit 1; }
cp "$work/landmarks.csv" "$prefix/share/skinbank/canonical_face_landmarks.csv"

if [[ -n $python ]]; then
  module_dir=$(dirname "$(find "$prefix" -name 'skinbank*.so' | head -1)")
  LD_PRELOAD=${SKINBANK_ASAN_RUNTIME:-} PYTHONPATH=$module_dir "$python" -c "
import skinbank, sys
t = str(skinbank.find_template())
assert t.startswith('$prefix/share/skinbank/'), t
v, f = skinbank.Bank('$work/bank.h5').reconstitute('f26')
assert len(v) == 30204, len(v)
"
fi

cmake -S "$consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$work/consumer" >/dev/null
"$work/consumer/consumer" "$work/bank.h5" f26 | tee "$work/consumer.txt"
grep -q "reconstituted f26: 30204 vertices" "$work/consumer.txt"
echo "install_test: ok"
