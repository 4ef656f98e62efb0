#!/bin/bash
# Session-5 pitch experiments (issue 12), docs/stretch-diagnosis.md section 5: the pitch round trip
# on the shared set (2 files per speaker) with the temporary LPVOX_X_* switches of this commit.
# usage: run.sh LABEL [ENV=VAL ...]
here=$(cd "$(dirname "$0")" && pwd)
label=$1; shift
mkdir -p /tmp/pitch2; cd "$here/../.."
rm -f /tmp/pitch2/$label.jsonl
env "$@" nice -n 10 /tmp/stretch/venv/bin/python scripts/stretch_bench.py --files-per-speaker 2 --per-speaker --jobs 2 --rows pitch1.2 --methods lpvox --lpvox "${LPVOX_BIN:-$here/../../target/release/lpvox}" --json /tmp/pitch2/$label.jsonl > /tmp/pitch2/$label.txt 2>&1
/tmp/stretch/venv/bin/python "$here/summ.py" /tmp/pitch2/$label.jsonl "$label $*"
