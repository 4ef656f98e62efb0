#!/usr/bin/env python3
"""Trains the letter-to-sound fallback shipped in the crate (src/lipsync/transcript/lts.bin).

    python3 -m venv /tmp/lts && /tmp/lts/bin/pip install numpy==2.4.6 scipy==1.17.1 scikit-learn==1.9.1
    /tmp/lts/bin/python scripts/train_lts.py

The method is that of Black, Lenzo & Pagel, "Issues in building general letter to sound rules"
(ESSCA 1998), as in Festival: every dictionary word is aligned letter by letter with its phones
(each letter gives nothing, one phone or a pair of phones, "x" -> K S), by hard EM on the
alignment probabilities; then one decision tree per letter predicts its phones from the letters
around it (WINDOW either side) and the phones already predicted for the letters before it
(PREVIOUS of them), read left to right. The trees are CART trees of scikit-learn on one-hot
features, so every question is "is the letter (or earlier phone) at offset k equal to v".

Held out: every dictionary word whose FNV-1a 32-bit hash of its bytes is 0 mod 20 (5 %), the
same rule as `lts::is_held_out` in the crate, whose unit test scores the shipped model on them.
The model is trained on the other 95 % (of the words of letters a-z and apostrophes only).
Deterministic: fixed random_state, sorted inputs; rerunning gives the same bytes.

Model file:
    b"LPVXLTS1", u8 WINDOW, u8 PREVIOUS, u16 LE class count
    per class: u8 phone count, the phones (index in Phone::ALL)
    26 x u32 LE: offset of the tree of each letter a..z from the start of the tree area
    the trees, nodes in preorder: u16 LE w; w & 0x8000: a leaf of class w & 0x7fff; else a
    question w = feature << 6 | value, followed by u24 LE: offset (within the tree area) of the
    "no" child; the "yes" child follows immediately.
Features: 0..2*WINDOW the letters at offsets -WINDOW..WINDOW (a-z = 0..25, 26 beyond the word);
then PREVIOUS features, the last phone predicted for the letter 1, 2, ... before (0..38, 39 when
that letter gave nothing, 40 before the word).
"""

import collections
import math
import os
import pickle
import sys

import numpy as np
import scipy.sparse as sp
from sklearn.tree import DecisionTreeClassifier

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_cmudict  # noqa: E402

WINDOW = int(os.environ.get("LTS_WINDOW", 4))
PREVIOUS = int(os.environ.get("LTS_PREVIOUS", 2))
MIN_LEAF = int(os.environ.get("LTS_MIN_LEAF", 5))
CCP = float(os.environ.get("LTS_CCP", 0.0))
# LTS_VALIDATE=1: train on the words with hash % 20 not in {0, 1}, score on hash % 20 == 1
# (for choosing the settings above without touching the held-out words).
VALIDATE = os.environ.get("LTS_VALIDATE") == "1"
PHONES = make_cmudict.PHONES
BEYOND = 26
NO_PHONE, BEFORE_WORD = 39, 40


def fnv1a32(b):
    h = 0x811C9DC5
    for c in b:
        h = ((h ^ c) * 0x01000193) & 0xFFFFFFFF
    return h


def eligible(word):
    return all("a" <= c <= "z" or c == "'" for c in word) and any("a" <= c <= "z" for c in word)


def letters(word):
    return [ord(c) - 97 for c in word if c != "'"]


def align(words, entries, iterations=6):
    """Hard-EM alignment: [(letters, [chunk per letter])] with chunk a tuple of 0-2 phones."""
    logp = collections.defaultdict(lambda: -12.0)
    for l in range(26):
        for p in range(len(PHONES)):
            logp[(l, (p,))] = 0.0
        logp[(l, ())] = -1.0
    pairs = []
    for it in range(iterations):
        counts = collections.Counter()
        pairs = []
        for w in words:
            ls = letters(w)
            for phones in entries[w]:
                ps = tuple(PHONES.index(p) for p in phones)
                n, m = len(ls), len(ps)
                if m > 2 * n:
                    continue
                inf = -1e18
                best = [[inf] * (m + 1) for _ in range(n + 1)]
                back = [[0] * (m + 1) for _ in range(n + 1)]
                best[0][0] = 0.0
                for i in range(1, n + 1):
                    l = ls[i - 1]
                    bi, bp = best[i], best[i - 1]
                    for j in range(0, m + 1):
                        s = bp[j] + logp[(l, ())]
                        k = 0
                        if j >= 1:
                            t = bp[j - 1] + logp[(l, ps[j - 1 : j])]
                            if t > s:
                                s, k = t, 1
                        if j >= 2:
                            t = bp[j - 2] + logp[(l, ps[j - 2 : j])]
                            if t > s:
                                s, k = t, 2
                        bi[j], back[i][j] = s, k
                if best[n][m] < -1e17:
                    continue
                chunks, j = [], m
                for i in range(n, 0, -1):
                    k = back[i][j]
                    chunks.append(ps[j - k : j])
                    j -= k
                chunks.reverse()
                for l, c in zip(ls, chunks):
                    counts[(l, c)] += 1
                pairs.append((ls, chunks))
        totals = collections.Counter()
        for (l, c), v in counts.items():
            totals[l] += v
        logp = collections.defaultdict(lambda: -30.0)
        for (l, c), v in counts.items():
            logp[(l, c)] = math.log(v / totals[l])
        print(f"alignment pass {it + 1}: {len(pairs)} pronunciations, {len(counts)} letter/chunk pairs",
              file=sys.stderr)
    return pairs


def features(ls, i, previous_chunks):
    f = []
    for o in range(-WINDOW, WINDOW + 1):
        k = i + o
        f.append(ls[k] if 0 <= k < len(ls) else BEYOND)
    for back in range(1, PREVIOUS + 1):
        k = i - back
        if k < 0:
            f.append(BEFORE_WORD)
        else:
            c = previous_chunks[k]
            f.append(c[-1] if c else NO_PHONE)
    return f


def one_hot(rows):
    n = len(rows)
    nf = len(rows[0])
    cols = np.array([[fi * 64 + v for fi, v in enumerate(r)] for r in rows], dtype=np.int32).ravel()
    data = np.ones(len(cols), dtype=np.float32)
    indptr = np.arange(0, n * nf + 1, nf)
    return sp.csr_matrix((data, cols, indptr), shape=(n, nf * 64))


def export_tree(tree, out):
    t = tree.tree_
    start = len(out)

    def node(k):
        if t.children_left[k] == -1:
            cls = int(tree.classes_[int(np.argmax(t.value[k][0]))])
            out.extend((0x8000 | cls).to_bytes(2, "little"))
            return
        q = int(t.feature[k])
        assert q < 0x8000
        out.extend(q.to_bytes(2, "little"))
        patch = len(out)
        out.extend(b"\0\0\0")
        # sklearn: left is feature <= 0.5 (not equal: "no"), right is "yes".
        node(t.children_right[k])
        out[patch : patch + 3] = len(out).to_bytes(3, "little")
        node(t.children_left[k])

    sys.setrecursionlimit(100000)
    node(0)
    return start


def predict(trees, classes_of, ls):
    chunks = []
    for i, l in enumerate(ls):
        tree = trees[l]
        if tree is None:
            chunks.append(())
            continue
        f = features(ls, i, chunks)
        row = one_hot([f])
        chunks.append(classes_of[int(tree.predict(row)[0])])
    return [p for c in chunks for p in c]


def edit_distance(a, b):
    d = list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        prev, d[0] = d[0], i
        for j in range(1, len(b) + 1):
            cur = min(d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] != b[j - 1]))
            prev, d[j] = d[j], cur
    return d[len(b)]


def main():
    text, _ = make_cmudict.fetch()
    entries = make_cmudict.parse(text)
    words = sorted(w for w in entries if eligible(w))
    bucket = {w: fnv1a32(w.encode()) % 20 for w in words}
    test_buckets = {1} if VALIDATE else {0}
    train = [w for w in words if bucket[w] != 0 and bucket[w] not in test_buckets]
    test = [w for w in words if bucket[w] in test_buckets]
    # The alignment is the slow part; it is cached (a pure function of the training words).
    cache = os.path.join(make_cmudict.CACHE, f"lts-alignment-{'validate' if VALIDATE else 'final'}.pickle")
    if os.path.exists(cache):
        with open(cache, "rb") as f:
            pairs = pickle.load(f)
    else:
        pairs = align(train, entries)
        with open(cache, "wb") as f:
            pickle.dump(pairs, f)
    chunk_counts = collections.Counter(c for _, cs in pairs for c in cs)
    classes = sorted(chunk_counts, key=lambda c: (len(c), c))
    class_ids = {c: i for i, c in enumerate(classes)}
    rows = collections.defaultdict(list)
    labels = collections.defaultdict(list)
    for ls, cs in pairs:
        for i, l in enumerate(ls):
            rows[l].append(features(ls, i, cs))
            labels[l].append(class_ids[cs[i]])
    trees = [None] * 26
    classes_of = {}
    for i, c in enumerate(classes):
        classes_of[i] = c
    for l in range(26):
        if not rows[l]:
            continue
        clf = DecisionTreeClassifier(min_samples_leaf=MIN_LEAF, ccp_alpha=CCP, random_state=0)
        clf.fit(one_hot(rows[l]), np.array(labels[l]))
        trees[l] = clf
    leaves = sum(t.get_n_leaves() for t in trees if t is not None)
    nodes = sum(t.tree_.node_count for t in trees if t is not None)
    print(f"{len(classes)} classes, {nodes} nodes, {leaves} leaves", file=sys.stderr)

    # Scored as the crate scores it: right when equal to any of the word's variants; phone
    # errors against the nearest variant.
    right = errors = length = 0
    for w in test:
        got = tuple(predict(trees, classes_of, letters(w)))
        refs = [tuple(PHONES.index(p) for p in v) for v in entries[w]]
        best = min(refs, key=lambda r: (edit_distance(got, r), len(r)))
        e = edit_distance(got, best)
        right += e == 0
        errors += e
        length += len(best)
    print(f"{'validation' if VALIDATE else 'held-out'} words: {len(test)}, word accuracy "
          f"{right / len(test):.4f}, phone error rate {errors / length:.4f}", file=sys.stderr)
    if VALIDATE:
        return

    out = bytearray(b"LPVXLTS1")
    out += bytes([WINDOW, PREVIOUS]) + len(classes).to_bytes(2, "little")
    for c in classes:
        out.append(len(c))
        out += bytes(c)
    area = bytearray()
    offsets = []
    for l in range(26):
        if trees[l] is None:
            # A letter never seen: one leaf giving nothing.
            offsets.append(len(area))
            area.extend((0x8000 | class_ids[()]).to_bytes(2, "little"))
        else:
            offsets.append(export_tree(trees[l], area))
    assert len(area) < 1 << 24
    for o in offsets:
        out += o.to_bytes(4, "little")
    out += area
    path = os.path.join(make_cmudict.ROOT, "src", "lipsync", "transcript", "lts.bin")
    with open(path, "wb") as f:
        f.write(out)
    print(f"{path}: {len(out)} bytes", file=sys.stderr)


if __name__ == "__main__":
    main()
