#!/usr/bin/env python3
"""Makes a copy of a labelled speech set whose transcripts are wrong, to score how much a wrong
text costs the transcript mode (issue 11: "a wrong transcript costs at most 0.10 of viseme
accuracy against the right one, and never fails the file").

    python3 scripts/wrong_text.py ../shared/data/speech /tmp/wrongtext [--replace-every 4] [--drop-every 7]
    lpvox eval --data /tmp/wrongtext --loso --models-dir DIR --text

Every folder of SRC with a metadata.tsv gets a folder in DST whose wav/ and align/ are symbolic
links to the originals (no audio is copied) and whose metadata.tsv has the same rows with the
text changed: counting the words of each line from 1, every Nth word (--replace-every) is
replaced by a word from a fixed list of common words, and every Mth word (--drop-every) is left
out (a word that is both is left out). Deterministic: the same arguments give the same files.
"""

import argparse
import csv
import os
import sys

# Common words, none of them chosen to sound like any other: the replacements cycle through them.
REPLACEMENTS = [
    "house", "river", "yellow", "garden", "window", "seven", "quickly", "morning", "paper",
    "table", "mountain", "orange", "pocket", "winter", "bright", "doctor", "little", "summer",
]


def wrong(text, replace_every, drop_every, counter):
    out = []
    for i, word in enumerate(text.split(), start=1):
        if drop_every and i % drop_every == 0:
            continue
        if replace_every and i % replace_every == 0:
            out.append(REPLACEMENTS[counter[0] % len(REPLACEMENTS)])
            counter[0] += 1
        else:
            out.append(word)
    return " ".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--replace-every", type=int, default=4)
    ap.add_argument("--drop-every", type=int, default=7)
    args = ap.parse_args()
    src = os.path.abspath(args.src)
    if os.path.exists(args.dst):
        sys.exit(f"wrong_text.py: {args.dst} exists; give a new folder")
    folders = sorted(
        d for d in os.listdir(src) if os.path.isfile(os.path.join(src, d, "metadata.tsv"))
    )
    if not folders:
        sys.exit(f"wrong_text.py: no folder with a metadata.tsv in {src}")
    counter = [0]
    words = [0, 0]
    for d in folders:
        os.makedirs(os.path.join(args.dst, d))
        for sub in ("wav", "align"):
            os.symlink(os.path.join(src, d, sub), os.path.join(args.dst, d, sub))
        with open(os.path.join(src, d, "metadata.tsv"), newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f, delimiter="\t"))
        text_col = rows[0].index("text")
        for row in rows[1:]:
            words[0] += len(row[text_col].split())
            row[text_col] = wrong(row[text_col], args.replace_every, args.drop_every, counter)
            words[1] += len(row[text_col].split())
        with open(os.path.join(args.dst, d, "metadata.tsv"), "w", newline="", encoding="utf-8") as f:
            csv.writer(f, delimiter="\t", lineterminator="\n").writerows(rows)
    print(
        f"{len(folders)} folders, {words[0]} words -> {words[1]} ({counter[0]} replaced): {args.dst}"
    )


if __name__ == "__main__":
    main()
