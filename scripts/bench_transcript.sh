#!/bin/sh
# Transcript-mode speed (issue 11): CPU time of `lpvox lipsync` on one core, with and without
# the text, on a ~20-minute file made by concatenating the shared speech's p226 files 17 times
# (written under a temporary folder, never into the repo). Prints the median of 5 runs each and
# the real-time factor.
# Usage: scripts/bench_transcript.sh REFS.json [SPEECH_DIR]
#   REFS: a reference set with a network (e.g. from `lpvox train`); SPEECH_DIR: ../shared/data/speech
set -eu
refs=$1
speech=${2:-${LPVOX_SPEECH_DIR:-../shared/data/speech}}
lpvox=${LPVOX:-target/release/lpvox}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
meta=$speech/vctk-4spk/metadata.tsv
files=$(awk -F'\t' 'NR>1 && $2=="p226" {print $1}' "$meta")
: > "$tmp/text.txt"
list=""
for i in $(seq 17); do
  for u in $files; do list="$list $speech/vctk-4spk/wav/$u.wav"; done
  awk -F'\t' 'NR>1 && $2=="p226" {printf "%s ", $NF}' "$meta" >> "$tmp/text.txt"
done
# shellcheck disable=SC2086
sox $list "$tmp/long.wav"
seconds=$(soxi -D "$tmp/long.wav")
for mode in plain text; do
  extra=""
  [ "$mode" = text ] && extra="-d $tmp/text.txt"
  for i in 1 2 3 4 5; do
    # shellcheck disable=SC2086
    /usr/bin/time -f "%U %S" -o "$tmp/t" taskset -c 0 "$lpvox" lipsync "$tmp/long.wav" \
      --refs "$refs" $extra -q -o "$tmp/out.json" 2>/dev/null
    awk '{print $1 + $2}' "$tmp/t"
  done | sort -n | sed -n 3p | awk -v s="$seconds" -v m="$mode" \
    '{printf "%s: median CPU %.2f s for %.0f s of audio: %.0fx real time\n", m, $1, s, s / $1}'
done
