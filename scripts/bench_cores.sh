#!/bin/sh
# Whole-command speed, × real time, of each lpvox command over a folder of speech: on one core
# (--jobs 1) and on all cores (--jobs = nproc). Decoding, resampling and writing included.
#
# Usage: scripts/bench_cores.sh [FILES] [SECONDS] [RUNS]   (defaults 16 files of 60 s, 3 runs)
# Needs sox (to loop the bundled samples into SECONDS-long files). Prints the median of RUNS.
set -eu
files=${1:-16}
seconds=${2:-60}
runs=${3:-3}
cores=$(nproc)
cd "$(dirname "$0")/.."
cargo build --release --quiet
lpvox=$PWD/target/release/lpvox
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One file of speech: the bundled samples (festival voices, 16 kHz) looped to SECONDS.
sox samples/slt-fox-16k-s16.wav samples/ked-hello-16k-s16.wav samples/slt-calibration-16k-s16.wav \
    "$work/loop.wav"
loop_s=$(soxi -D "$work/loop.wav")
repeats=$(awk -v s="$seconds" -v l="$loop_s" 'BEGIN { print int(s / l) + 1 }')
mkdir "$work/in"
sox "$work/loop.wav" "$work/in/speech.wav" repeat "$repeats" trim 0 "$seconds"
i=1
while [ "$i" -lt "$files" ]; do
    cp "$work/in/speech.wav" "$work/in/speech-$i.wav"
    i=$((i + 1))
done
total=$((files * seconds))

now() { date +%s.%N; }

# Median of the RUNS wall times of `lpvox $command in -O out --jobs $jobs`.
median_wall() {
    jobs=$1
    shift
    r=0
    : > "$work/times"
    while [ "$r" -lt "$runs" ]; do
        rm -rf "$work/out"
        start=$(now)
        "$lpvox" "$@" "$work/in" -O "$work/out" --jobs "$jobs" --quiet
        end=$(now)
        echo "$end - $start" | bc -l >> "$work/times"
        r=$((r + 1))
    done
    sort -g "$work/times" | awk '{ t[NR] = $1 } END { print t[int((NR + 1) / 2)] }'
}

printf '%s files x %s s of speech, %s cores, median of %s runs\n' "$files" "$seconds" "$cores" "$runs"
printf '%-34s %14s %14s %8s\n' "command" "1 core (x rt)" "$cores cores (x rt)" "speed-up"
for command in "analyze" "lipsync -f rhubarb-tsv" "lipsync -f json" "resynth" "robot" \
    "stretch --tempo 0.8"; do
    # shellcheck disable=SC2086 # the command's words are meant to split
    one=$(median_wall 1 $command)
    # shellcheck disable=SC2086
    all=$(median_wall "$cores" $command)
    awk -v c="lpvox $command" -v t="$total" -v one="$one" -v all="$all" -v n="$cores" \
        'BEGIN { printf "%-34s %14.0f %14.0f %7.2fx\n", c, t / one, t / all, one / all }'
done
