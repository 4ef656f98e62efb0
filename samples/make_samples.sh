#!/usr/bin/env bash
# Regenerates the bundled speech samples. Needs Debian's festival, festvox-us-slt-hts,
# festvox-kdlpc16k, sox (with libsox-fmt-all) and ffmpeg:
#   apt-get install festival festvox-us-slt-hts festvox-kdlpc16k sox libsox-fmt-all ffmpeg
# Festival's kal voice and espeak-ng are deliberately not used: they are kept for evaluation.
set -euo pipefail
cd "$(dirname "$0")"

say() { # voice rate text out
    local voice=$1 rate=$2 text=$3 out=$4 tmp
    tmp=$(mktemp --suffix=.wav)
    printf '%s\n' "$text" > "$tmp.txt"
    text2wave -eval "(voice_$voice)" -F "$rate" -otype riff -o "$tmp" "$tmp.txt"
    # Trim leading/trailing silence to 0.15 s, normalise to -3 dBFS, no dither (sox -R).
    sox -R "$tmp" -b 16 "$out" silence 1 0.02 0.1% reverse silence 1 0.02 0.1% reverse pad 0.15 0.15 gain -n -3
    rm -f "$tmp" "$tmp.txt"
}

say cmu_us_slt_arctic_hts 16000 "The quick brown fox jumps over the lazy dog, then hides in the hat." slt-fox-16k-s16.wav
say ked_diphone 16000 "Hello, my name is Ked. I can say hot, hit, and hoot for you." ked-hello-16k-s16.wav

# The same clip in the other formats lpvox reads (decoder tests and docs).
sox -R slt-fox-16k-s16.wav -r 44100 -c 2 -b 24 slt-fox-44k1-s24-stereo.wav trim 0 1.5
sox -R slt-fox-16k-s16.wav -e floating-point -b 32 slt-fox-16k-f32.wav
sox -R slt-fox-16k-s16.wav -b 8 -e unsigned-integer slt-fox-16k-u8.wav
sox -R slt-fox-16k-s16.wav slt-fox-16k.flac
ffmpeg -loglevel error -y -i slt-fox-16k-s16.wav -c:a libvorbis -q:a 4 -fflags +bitexact -map_metadata -1 slt-fox-16k.ogg
ffmpeg -loglevel error -y -i slt-fox-16k-s16.wav -c:a libmp3lame -b:a 64k -fflags +bitexact -map_metadata -1 slt-fox-16k.mp3
ls -l  # (all of the above)

# The calibration recording (the README, "Lip-sync"): hate hat hot heed head hit hoe hug hoot, then a
# held mmm, sss, fff, each followed by a pause — for `lpvox calibrate` and its tests.
calibration() { # voice out
    local voice=$1 out=$2 dir parts=()
    dir=$(mktemp -d)
    cat > "$dir/say.scm" <<SCM
(voice_$voice)
(lex.add.entry '("mmm" n (((m m m m m m) 1))))
(lex.add.entry '("sss" n (((s s s s) 1))))
(lex.add.entry '("fff" n (((f f f f) 1))))
(define (say word) (utt.save.wave (SynthText word) (string-append "$dir/" word ".wav") 'riff))
(mapcar say '("hate" "hat" "hot" "heed" "head" "hit" "hoe" "hug" "hoot" "mmm" "sss" "fff"))
SCM
    festival -b "$dir/say.scm"
    sox -R -n -r 16000 -c 1 -b 16 "$dir/pause.wav" trim 0 0.45
    for w in hate hat hot heed head hit hoe hug hoot mmm sss fff; do
        sox -R "$dir/$w.wav" -r 16000 -b 16 "$dir/$w-t.wav" silence 1 0.01 0.5% reverse silence 1 0.01 0.5% reverse
        parts+=("$dir/$w-t.wav" "$dir/pause.wav")
    done
    sox -R "$dir/pause.wav" "${parts[@]}" -b 16 "$out" gain -n -3
    rm -rf "$dir"
}
calibration cmu_us_slt_arctic_hts slt-calibration-16k-s16.wav
ls -l slt-calibration-16k-s16.wav
