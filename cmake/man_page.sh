#!/usr/bin/env bash
# Makes the man page of skinbank from its --help (help2man), with every command's --help as a section.
#   man_page.sh SKINBANK OUTPUT
set -euo pipefail
exe=$1 out=$2
include=$(mktemp)
trap 'rm -f "$include"' EXIT
{
  echo "[COMMANDS]"
  for cmd in $("$exe" --help | awk '/^Subcommands:/ {on = 1; next} on && NF {print $1}'); do
    echo ".SS $cmd"
    echo ".nf"
    "$exe" "$cmd" --help | sed -e 's/\\/\\\\/g' -e 's/^\([.'"'"']\)/\\\&\1/'
    echo ".fi"
  done
  echo "[ENVIRONMENT]"
  echo "SKINBANK_TEMPLATE, SKINBANK_TEMPLATE_LANDMARKS: the template mesh and its feature points."
  echo "SKINBANK_DATA: the folder holding canonical_face_model.obj and canonical_face_landmarks.csv"
  echo "(else the installation's share/skinbank, else the source tree's data folder)."
  echo "SKINBANK_TIMINGS=1: log every stage with its time and memory to stderr."
} >"$include"
help2man --no-info --name "fit face scans, bank their 3D skin, reconstitute faces at full resolution" \
  --include "$include" --output "$out" "$exe"
