#!/usr/bin/env bash
# Synthetic English speech with EXACT phone labels (the synthesizers' own segment times), in the
# layout of ../shared/data/speech/<set>/, for training the lip-sync model (issue 10):
#
#   scripts/make_training_corpus.sh OUT_DIR [--sets NAME,...] [--max-utts N]
#
# writes OUT_DIR/train/<set>/ (training voices) and OUT_DIR/heldout/<set>/ (test voices; NEVER
# train on them), each with wav/<utt>.wav (16 kHz 16-bit mono), align/<utt>.tsv (phones),
# align/<utt>.words.tsv, metadata.tsv, conditions.tsv (speaking rate/pitch per utterance) and
# LICENSE-or-SOURCE.txt; then OUT_DIR/label_checks.txt and OUT_DIR/phone_counts.tsv (level and
# zero-crossing checks of the labels, per-phone counts). The usual OUT_DIR is /work/corpus.
#
#   train:   flite-awb (M, Scottish), flite-rms (M, US), flite-slt (F, US),
#            festival-slt-hts (F, US, HTS)                       330 utterances, 30-35 min each
#   heldout: flite-kal16 (M, US), festival-kal-diphone (M, US),
#            espeak-ng-en-us (M), espeak-ng-en-us-f (F)          55 utterances, 4.3-5.9 min each
#
# Text: WordNet 3.0 usage examples (Debian wordnet-base), minus any that share a 5-word run with a
# text of the shared speech set ($LPVOX_SPEECH_DIR, default ../shared/data/speech next to the
# repository; without it, the 10 overlaps listed in corpus.py are excluded all the same).
# Voices, conditions, the phone mapping and the checks: scripts/corpus/corpus.py and
# scripts/README-corpus.md.
#
# Dependencies (Debian): flite flite1-dev (voices awb rms slt kal16 and their libraries),
# festival festvox-us-slt-hts festvox-kallpc16k, espeak-ng (libespeak-ng1), wordnet-base, sox,
# a C compiler, python3 (standard library only):
#   apt-get install flite flite1-dev festival festvox-us-slt-hts festvox-kallpc16k \
#       espeak-ng wordnet-base sox gcc python3
# Deterministic: the same command writes the same files (sha256sum them twice to check).
# Run time: 7-8 minutes on the 2-core development machine while other builds ran (synthesis is
# one process at a time; the checks take ~1 min); output 285 MB, 4646 files.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?usage: make_training_corpus.sh OUT_DIR [--sets NAME,...] [--max-utts N]}
shift

missing=()
for tool in flite festival espeak-ng sox cc python3; do
    command -v "$tool" >/dev/null || missing+=("$tool")
done
[ -f /usr/include/flite/flite.h ] || missing+=(flite1-dev)
[ -f /usr/share/wordnet/data.noun ] || missing+=(wordnet-base)
[ -d /usr/share/festival/voices/us/cmu_us_slt_arctic_hts ] || missing+=(festvox-us-slt-hts)
[ -d /usr/share/festival/voices/english/kal_diphone ] || missing+=(festvox-kallpc16k)
if [ ${#missing[@]} -gt 0 ]; then
    echo "make_training_corpus.sh: missing ${missing[*]} (see the header for apt-get install)" >&2
    exit 1
fi

shared=${LPVOX_SPEECH_DIR:-$here/../../shared/data/speech}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cc -O2 -Wall -o "$work/flite_align" "$here/corpus/flite_align.c" -I/usr/include/flite \
    -lflite_cmu_us_awb -lflite_cmu_us_rms -lflite_cmu_us_slt -lflite_cmu_us_kal16 \
    -lflite_usenglish -lflite_cmulex -lflite -lm
mkdir -p "$out"
python3 "$here/corpus/corpus.py" build "$out" --flite-align "$work/flite_align" \
    --shared-dir "$shared" "$@"
