#!/usr/bin/env python3
"""Praat's voicing decisions for every wav under the given dataset folders (shared layout).

Writes one line per utterance: `folder/utt<TAB>speaker<TAB>step_s<TAB>t0_s<TAB>bits`, where bits
is '1'/'0' per Praat frame (To Pitch (ac) with Praat's defaults: 75-600 Hz, time step 0.01 s)
and F0 values are written alongside as a comma list (0 for unvoiced).

    pip install praat-parselmouth
    python3 scripts/praat_voicing.py ../shared/data/speech > tests/data/praat_voicing.tsv
"""
import csv
import pathlib
import sys

import parselmouth


def main():
    roots = [pathlib.Path(a) for a in sys.argv[1:]] or [pathlib.Path("../shared/data/speech")]
    print("# utt\tspeaker\tstep_s\tt0_s\tf0_hz (0 = unvoiced), Praat To Pitch (ac) defaults via parselmouth",
          parselmouth.PRAAT_VERSION)
    for root in roots:
        for meta in sorted(root.glob("*/metadata.tsv")):
            folder = meta.parent
            with open(meta) as fh:
                rows = list(csv.DictReader(fh, delimiter="\t"))
            for row in rows:
                wav = folder / "wav" / f"{row['utt']}.wav"
                pitch = parselmouth.Sound(str(wav)).to_pitch()
                f0 = pitch.selected_array["frequency"]
                values = ",".join("0" if v == 0 else f"{v:.1f}" for v in f0)
                print(f"{folder.name}/{row['utt']}\t{row['speaker']}\t{pitch.time_step:.6f}\t{pitch.xs()[0]:.6f}\t{values}")


if __name__ == "__main__":
    main()
