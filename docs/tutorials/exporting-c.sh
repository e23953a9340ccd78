#!/usr/bin/env bash
# Tutorial "Exporting C" (docs/tutorials/exporting-c.md).
# Usage: bash docs/tutorials/exporting-c.sh [FOLDER]
# Everything it writes goes into FOLDER (default: a new temporary folder).
# Needs a C compiler: cc, or the one $CC names.
# tests/integration/test_tutorials.py runs it and checks what it writes.
set -euo pipefail

# --8<-- [start:setup]
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"   # docs/tutorials: the tutorial's files
out="${1:-$(mktemp -d)}"                                 # every output goes in here
mkdir -p "$out" && cd "$out"
cp "$here/exporting-c-main.c" "$here/exporting-c-check.py" .
echo "working in $PWD"
# --8<-- [end:setup]

# --8<-- [start:export]
iadrc export c --preset designed-x500 --controller iadrc --vehicle x500 --out lib
head -n 14 lib/iadrc.h             # the provenance: version, preset, vehicle, T, digests
# --8<-- [end:export]

# --8<-- [start:compile]
"${CC:-cc}" -std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off -I lib \
    exporting-c-main.c lib/iadrc.c -lm -o step      # CC: another compiler, e.g. clang
./step | tee steps.txt
# --8<-- [end:compile]

# --8<-- [start:check]
python exporting-c-check.py steps.txt     # exit 1 if C and Python differ
# --8<-- [end:check]
