#!/usr/bin/env python3
"""Speaking rate and F0 of a built corpus, per set and per speaking condition.

  python3 scripts/corpus/conditions_report.py CORPUS_DIR [FILES_PER_CONDITION]

For every set under CORPUS_DIR/{train,heldout}/ and every distinct condition in its
conditions.tsv (duration_stretch, f0_target_hz, resample_factor): the number of files, the
speaking rate in phones per second of speech (sil excluded, from align/*.tsv, all files), and the
median over up to FILES_PER_CONDITION files (default 6, the first ones) of each file's mean F0,
measured by Praat (`praat --run`, Debian package praat; autocorrelation pitch, 60-500 Hz). It
shows whether a condition really changed what it claims to change.
"""
import os
import statistics
import subprocess
import sys
import tempfile

PRAAT_SCRIPT = """form f0
  sentence file
endform
s = Read from file: file$
p = To Pitch: 0, 60, 500
m = Get mean: 0, 0, "Hertz"
writeInfoLine: fixed$(m, 2)
"""


def read_tsv(path):
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split("\t")
        return [dict(zip(header, line.rstrip("\n").split("\t"))) for line in f if line.strip()]


def phones_per_s(align_path):
    n, speech_s = 0, 0.0
    for row in read_tsv(align_path):
        if row["phone"] != "sil":
            n += 1
            speech_s += float(row["end_s"]) - float(row["start_s"])
    return n / speech_s if speech_s > 0 else float("nan")


def mean_f0(script, wav):
    out = subprocess.run(["praat", "--run", script, wav], check=True, capture_output=True,
                         text=True).stdout.strip()
    return float(out) if out and out != "--undefined--" else float("nan")


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit("usage: conditions_report.py CORPUS_DIR [FILES_PER_CONDITION]")
    root = sys.argv[1]
    per_cond = int(sys.argv[2]) if len(sys.argv) == 3 else 6
    with tempfile.NamedTemporaryFile("w", suffix=".praat", delete=False) as f:
        f.write(PRAAT_SCRIPT)
        script = f.name
    try:
        print("set\tduration_stretch\tf0_target_hz\tresample_factor\tfiles\tphones_per_s"
              "\tf0_hz_median\tf0_files")
        for split in ("train", "heldout"):
            base = os.path.join(root, split)
            if not os.path.isdir(base):
                continue
            for name in sorted(os.listdir(base)):
                d = os.path.join(base, name)
                cond_path = os.path.join(d, "conditions.tsv")
                if not os.path.isfile(cond_path):
                    continue
                groups = {}
                for row in read_tsv(cond_path):
                    key = (row["duration_stretch"], row["f0_target_hz"], row["resample_factor"])
                    groups.setdefault(key, []).append(row["utt"])
                for key in sorted(groups, key=lambda k: tuple(float(v) for v in k)):
                    utts = groups[key]
                    rate = statistics.mean(
                        phones_per_s(os.path.join(d, "align", u + ".tsv")) for u in utts)
                    f0s = [mean_f0(script, os.path.join(d, "wav", u + ".wav"))
                           for u in utts[:per_cond]]
                    f0s = [v for v in f0s if v == v]
                    f0 = statistics.median(f0s) if f0s else float("nan")
                    print(f"{split}/{name}\t{key[0]}\t{key[1]}\t{key[2]}\t{len(utts)}"
                          f"\t{rate:.2f}\t{f0:.1f}\t{len(f0s)}")
    finally:
        os.unlink(script)


if __name__ == "__main__":
    main()
