#!/usr/bin/env bash
# Synthetic training speech with exact phone times, in the shared layout (metadata.tsv, wav/,
# align/), for `lpvox train --data` and `lpvox eval --loso --train-data`:
#
#   scripts/make_festival_speech.sh OUT_DIR [SENTENCES_PER_VOICE [VOICE...]]
#
# Voices: by default festival's cmu_us_slt_arctic_hts (female, HTS) and ked_diphone (male,
# diphone), which may be used for training. kal_diphone (male) is for evaluation only — never
# train on it (nor on espeak-ng) — e.g. `make_festival_speech.sh /tmp/kal 40 kal_diphone`.
# Text: sentences of /usr/share/common-licenses/GPL-3 (present on every Debian system), a
# different run of sentences for each voice. Output is deterministic (sox -R, no dither).
# Needs festival, festvox-us-slt-hts, festvox-kdlpc16k, sox.
set -euo pipefail
out=${1:?usage: make_festival_speech.sh OUT_DIR [SENTENCES_PER_VOICE [VOICE...]]}
per_voice=${2:-150}
shift $(( $# >= 2 ? 2 : $# ))
voices=("$@")
[ ${#voices[@]} -gt 0 ] || voices=(cmu_us_slt_arctic_hts ked_diphone)
text=/usr/share/common-licenses/GPL-3
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One sentence per line: join the text, split at . ; : ? !, keep 6-30 word sentences of
# plain words.
tr '\n' ' ' < "$text" | sed 's/[.;:?!]/\n/g' | sed 's/[^A-Za-z ,'"'"'-]//g; s/  */ /g; s/^ //; s/ $//' \
    | awk 'NF >= 6 && NF <= 30' > "$work/sentences.txt"

voice_dir() { # voice name -> folder
    case $1 in
        cmu_us_slt_arctic_hts) echo festival-slt ;;
        ked_diphone) echo festival-ked ;;
        kal_diphone) echo festival-kal ;;
        *) echo "unknown voice $1" >&2; exit 1 ;;
    esac
}

offset=0
for voice in "${voices[@]}"; do
    dir="$out/$(voice_dir $voice)"
    speaker=$(voice_dir $voice)
    mkdir -p "$dir/wav" "$dir/align" "$work/$speaker"
    printf 'utt\tspeaker\tsex\taccent\tduration_s\tsuggested_split\ttext\n' > "$dir/metadata.tsv"
    sed -n "$((offset + 1)),$((offset + per_voice))p" "$work/sentences.txt" > "$work/$speaker.txt"
    offset=$((offset + per_voice))
    {
        echo "(voice_$voice)"
        n=0
        while IFS= read -r line; do
            n=$((n + 1))
            id=$(printf '%s_%04d' "$speaker" "$n")
            esc=${line//\"/}
            echo "(set! u (SynthText \"$esc\"))"
            echo "(utt.save.wave u \"$work/$speaker/$id.wav\" 'riff)"
            echo "(utt.save.segs u \"$work/$speaker/$id.segs\")"
        done < "$work/$speaker.txt"
    } > "$work/$speaker.scm"
    festival -b "$work/$speaker.scm"
    n=0
    while IFS= read -r line; do
        n=$((n + 1))
        id=$(printf '%s_%04d' "$speaker" "$n")
        sox -R "$work/$speaker/$id.wav" -r 16000 -b 16 "$dir/wav/$id.wav"
        dur=$(soxi -D "$dir/wav/$id.wav")
        # Festival's segs: "end_time 100 phone" per line after a "#" line. Radio phones to
        # ARPAbet: ax→AH, axr→ER, dx→T, el→L, em→M, en→N, nx→N, hv→HH, pau→sil.
        awk -v dur="$dur" 'BEGIN { print "start_s\tend_s\tphone"; start = 0 }
            /^#/ { body = 1; next }
            body && NF >= 3 {
                p = $3
                m["ax"] = "AH"; m["axr"] = "ER"; m["dx"] = "T"; m["el"] = "L"; m["em"] = "M"
                m["en"] = "N"; m["nx"] = "N"; m["hv"] = "HH"; m["pau"] = "sil"; m["h#"] = "sil"
                q = (p in m) ? m[p] : toupper(p)
                end = $1 + 0
                if (end > dur) end = dur
                if (end > start) printf "%.3f\t%.3f\t%s\n", start, end, q
                start = end
            }
            END { if (start < dur) printf "%.3f\t%.3f\tsil\n", start, dur }' \
            "$work/$speaker/$id.segs" > "$dir/align/$id.tsv"
        sex=M; [ "$speaker" = festival-slt ] && sex=F
        printf '%s\t%s\t%s\tUS (synthetic)\t%.3f\ttrain\t%s\n' "$id" "$speaker" "$sex" "$dur" "$line" >> "$dir/metadata.tsv"
    done < "$work/$speaker.txt"
done
echo "wrote $(find "$out" -path '*/wav/*.wav' | wc -l) files under $out" >&2
