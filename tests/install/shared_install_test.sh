#!/usr/bin/env bash
# BUILD_SHARED_LIBS: the libraries a bank reader needs (skinbank_pipeline_core and what it links),
# built shared in a build folder of their own, installed alone (cmake --install --component library),
# moved, and the docs' example built against them with a C++-only project. The example links the
# shared libraries and none of their dependencies, and reconstitutes a bank that SKINBANK (the
# build's command) made.
#   shared_install_test.sh SOURCE_DIR DATA_DIR SKINBANK [GENERATOR]
set -euo pipefail
source=$1 data=${SKINBANK_DATA:-$2} skinbank=$3 generator=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() {
  echo "shared_install_test: $*" >&2
  exit 1
}

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
cmake -S "$source" -B "$work/build" ${generator:+-G "$generator"} -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DBUILD_SHARED_LIBS=ON -DSKINBANK_BUILD_TESTS=OFF -DSKINBANK_BUILD_BENCHMARKS=OFF \
      -DSKINBANK_BUILD_PYTHON=OFF -DSKINBANK_BUILD_MPI=OFF "${launcher[@]}" >/dev/null
cmake --build "$work/build" --target skinbank_library >/dev/null
cmake --install "$work/build" --component library --prefix "$work/prefix" >/dev/null
mv "$work/prefix" "$work/moved"
prefix=$work/moved
compgen -G "$prefix/lib/libskinbank_pipeline_core.so*" >/dev/null || fail "libskinbank_pipeline_core.so is not installed"

cmake -S "$source/tests/install/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$work/consumer" --target reconstitute_example >/dev/null
example=$work/consumer/reconstitute_example
readelf -d "$example" > "$work/dynamic.txt"
grep -q 'NEEDED.*libskinbank_pipeline_core\.so' "$work/dynamic.txt" || fail "the example does not link the shared library: $(cat "$work/dynamic.txt")"
# Its link command names none of the libraries' private dependencies.
if grep -r -i -o '[^ ]*\(dlib\|openvdb\|openexr\|freetype\|hdf5\|embree\)[^ ]*' --include=link.txt --include=build.ninja "$work/consumer"; then
  fail "the example links a dependency of the libraries itself (above)"
fi
echo "shared_install_test: example $(stat -c %s "$example") bytes"

unset SKINBANK_DATA SKINBANK_TEMPLATE SKINBANK_TEMPLATE_LANDMARKS
SKINBANK_DATA=$data "$skinbank" add "$work/bank.h5" "$data/facefuns/f26.ply" --id f26 >/dev/null
# The moved libraries find each other through their own run path ($ORIGIN).
env -u LD_LIBRARY_PATH "$example" "$work/bank.h5" f26 "$work/faces" | tee "$work/out.txt"
grep -q "round trip: 30204 vertices" "$work/out.txt" || fail "the round trip is wrong"
echo "shared_install_test: ok"
