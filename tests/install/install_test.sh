#!/usr/bin/env bash
# Installs the build into a fresh prefix, moves the prefix elsewhere, and checks that the moved
# installation works on its own: skinbank finds its template and skinbank-print relative to itself,
# the Python module is where the interpreter looks for the prefix (here the user base) and imports
# from there, and C++-only CMake projects build against it with find_package(skinbank CONFIG): the
# example of docs/library.md, and a consumer that links none of the heavy libraries.
#   install_test.sh BUILD_DIR SOURCE_DIR DATA_DIR [PYTHON]
# The scans are read from SKINBANK_DATA when it is set (as every test reads them), else DATA_DIR.
set -euo pipefail
build=$1 source=$2 data=${SKINBANK_DATA:-$3} python=${4:-}
consumer=$source/tests/install/consumer
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() {
  echo "install_test: $*" >&2
  exit 1
}

# The prefix is made the user base, so that the module goes to its user site-packages, as it does
# for --prefix ~/.local.
PYTHONUSERBASE=$work/prefix cmake --install "$build" --prefix "$work/prefix" >/dev/null
mv "$work/prefix" "$work/moved"
prefix=$work/moved
for f in bin/skinbank bin/skinbank-print share/skinbank/canonical_face_model.obj \
         share/skinbank/canonical_face_landmarks.csv include/skinbank/pipeline/reconstitute.h \
         include/skinbank/core/types.h include/skinbank/compute/detail_correction.h \
         lib/cmake/skinbank/skinbankConfig.cmake; do
  [[ -e $prefix/$f ]] || fail "$f is not installed"
done
# A library's detail/ folders are its own steps, not its API.
if found=$(find "$prefix/include" -name detail) && [[ -n $found ]]; then
  fail "detail folders are installed: $found"
fi
# Every project header an installed header includes is installed too (none is an internal one).
while IFS= read -r -d '' header; do
  while IFS= read -r included; do
    [[ -e $prefix/include/skinbank/$included ]] || fail "${header#"$prefix"/} includes $included, which is not installed"
  done < <(sed -n 's/^#include "\(\(core\|compute\|stream\|store\|pipeline\)\/[^"]*\)".*/\1/p' "$header")
done < <(find "$prefix/include/skinbank" -name '*.h' -print0)

# Installed executables and libraries carry no debug information (unless the build keeps it).
if ! grep -q '^SKINBANK_INSTALL_DEBUG_INFO:BOOL=ON' "$build/CMakeCache.txt"; then
  while IFS= read -r -d '' f; do
    if readelf -S "$f" 2>/dev/null | grep -q '\.debug_info'; then fail "$f has debug information"; fi
  done < <(find "$prefix/bin" "$prefix/lib" -type f \( -name 'skinbank*' -o -name 'lib*.a' -o -name '*.so*' \) -print0)
fi
echo "install_test: prefix $(du -sm "$prefix" | cut -f1) MB"

# The core package links none of the heavy dependencies: those belong to its components.
if grep -n -i 'dlib\|openvdb\|openexr' "$prefix/lib/cmake/skinbank/skinbankTargets.cmake"; then
  fail "the core targets link a heavy dependency (above)"
fi

unset SKINBANK_DATA SKINBANK_TEMPLATE SKINBANK_TEMPLATE_LANDMARKS

# skinbank-print is found beside the moved skinbank.
"$prefix/bin/skinbank" print --help >/dev/null

# The moved installation's template is the one used: spoilt, it is what the error names.
"$prefix/bin/skinbank" add "$work/bank.h5" "$data/facefuns/f26.ply" --id f26 >/dev/null
"$prefix/bin/skinbank" add "$work/bank.h5" "$data/facefuns/m56.ply" --id m56 >/dev/null
cp "$prefix/share/skinbank/canonical_face_landmarks.csv" "$work/landmarks.csv"
echo "name,vertex" > "$prefix/share/skinbank/canonical_face_landmarks.csv"
if out=$("$prefix/bin/skinbank" fit "$data/facefuns/f26.ply" -o "$work/base.ply" 2>&1); then
  fail "fit succeeded with a spoilt installed template"
fi
grep -q "$prefix/share/skinbank/canonical_face_landmarks.csv" <<<"$out" ||
  fail "the error does not name the installed template: $out"
cp "$work/landmarks.csv" "$prefix/share/skinbank/canonical_face_landmarks.csv"

if [[ -n $python ]]; then
  site=$prefix/$(PYTHONUSERBASE=$prefix "$python" "$source/cmake/python_site_packages.py" "$prefix")
  compgen -G "$site/skinbank*.so" >/dev/null || fail "the module is not in $site: $(find "$prefix" -name 'skinbank*.so')"
  for stub in "$source"/python/*.pyi; do
    [[ -e $stub ]] || continue
    [[ -e $site/$(basename "$stub") ]] || fail "$(basename "$stub") is not installed beside the module"
  done
  # No PYTHONPATH: the user site-packages of the (moved) user base is on sys.path.
  env -u PYTHONPATH "LD_PRELOAD=${SKINBANK_ASAN_RUNTIME:-}" PYTHONUSERBASE=$prefix "$python" -c "
import skinbank
assert skinbank.__file__.startswith('$site/'), skinbank.__file__
t = str(skinbank.find_template())
assert t.startswith('$prefix/share/skinbank/'), t
v = skinbank.Bank('$work/bank.h5').reconstitute('f26').vertices
assert len(v) == 30204, len(v)
"
fi

# docs/library.md shows the example's source as it is built here.
awk '/^```cpp$/ {inside = 1; next} /^```$/ {inside = 0} inside' "$source/docs/library.md" > "$work/shown.cpp"
diff -u "$consumer/reconstitute_example.cpp" "$work/shown.cpp" >&2 ||
  fail "docs/library.md does not show tests/install/consumer/reconstitute_example.cpp as it is"

cmake -S "$consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$work/consumer" >/dev/null
"$work/consumer/consumer" "$work/bank.h5" f26 | tee "$work/consumer.txt"
grep -q "reconstituted f26: 30204 vertices" "$work/consumer.txt" || fail "the consumer's reconstitution is wrong"
grep -qx "template: $prefix/share/skinbank/canonical_face_model.obj" "$work/consumer.txt" ||
  fail "the consumer does not find the installed template"
# Its link command names none of the heavy libraries (the linker's --as-needed would hide them from
# the executable's NEEDED entries).
if grep -r -i -o '[^ ]*\(dlib\|openvdb\|openexr\)[^ ]*' --include=link.txt --include=build.ninja "$work/consumer"; then
  fail "a consumer of the core package links a heavy library (above)"
fi

"$work/consumer/reconstitute_example" "$work/bank.h5" f26 "$work/faces" | tee "$work/example.txt"
grep -q "round trip: 30204 vertices" "$work/example.txt" || fail "the example's round trip is wrong"
grep -q "exaggerated 0.5 against the center face of f26,m56" "$work/faces/f26_50.ply" ||
  fail "the exaggerated face does not record its exaggeration"
if cmp -s <(sed '/^comment/d' "$work/faces/f26.ply") <(sed '/^comment/d' "$work/faces/f26_50.ply"); then
  fail "the exaggerated face is the round trip"
fi

# The components resolve too (configured only: building them would link the heavy libraries).
cmake -S "$consumer" -B "$work/consumer-all" -DCMAKE_PREFIX_PATH="$prefix" \
      "-DSKINBANK_COMPONENTS=landmarks;print;export" >/dev/null ||
  fail "find_package(skinbank COMPONENTS landmarks print export) fails"
echo "install_test: ok"
