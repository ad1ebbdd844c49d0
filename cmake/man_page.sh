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
  echo "[EXIT STATUS]"
  echo "0: success. 1: bad input (a file that cannot be read or is malformed, a bank that cannot be"
  echo "opened, a refused fit, a failed row of build or augment --manifest); the command prints one line"
  echo "\\fBskinbank <command>: <file>: <problem>\\fR on stderr and leaves the bank as it was. 2: a usage"
  echo "error (an unknown command or option, with the nearest one suggested; a missing argument; a value"
  echo "out of its range or not finite; an option that does not apply); nothing is read or written."
  echo "With --json, an error is also printed on stdout as an object with the keys error, command, file"
  echo "and option."
  echo "[EXAMPLES]"
  echo ".nf"
  echo "skinbank add bank.h5 igea.ply --id igea            # fit, capture the skin, store"
  echo "skinbank add bank.h5 scan.ply --id anna --unit mm --landmarks anna.pp"
  echo "skinbank build bank.h5 --manifest scans.csv --jobs 2"
  echo "skinbank list bank.h5                              # subjects, mapped fraction of what the template covers"
  echo "skinbank reconstitute bank.h5 --skin igea -o igea_back.ply             # exact round trip"
  echo "skinbank reconstitute bank.h5 --skin igea --exaggerate 0.75 -o c.ply   # caricature"
  echo "skinbank reconstitute bank.h5 --skin igea --shape f26 -o t.ply         # skin transfer"
  echo "skinbank augment bank.h5 lowres.ply --skin igea -o out.ply"
  echo "skinbank render out.ply --view front,left -o out.png"
  echo "skinbank print bank.h5 --skin igea -o igea.stl --height 60mm"
  echo "skinbank verify bank.h5 --json"
  echo ".fi"
  echo "[ENVIRONMENT]"
  echo "SKINBANK_TEMPLATE, SKINBANK_TEMPLATE_LANDMARKS: the template mesh and its feature points."
  echo "SKINBANK_DATA: the folder holding canonical_face_model.obj and canonical_face_landmarks.csv"
  echo "(else the installation's share/skinbank, else the source tree's data folder)."
  echo "SKINBANK_TIMINGS=1: log every stage with its time and memory to stderr."
  echo "SKINBANK_PROGRESS=1: draw the progress line even when stderr is not a terminal."
} >"$include"
help2man --no-info --name "fit face scans, bank their 3D skin, reconstitute faces at full resolution" \
  --include "$include" --output "$out" "$exe"
