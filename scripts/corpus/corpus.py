#!/usr/bin/env python3
"""Synthetic speech with the synthesizers' own phone times, in the layout of
../shared/data/speech/<set>/ (wav/, align/<utt>.tsv, align/<utt>.words.tsv, metadata.tsv).

Driven by scripts/make_training_corpus.sh, which documents the dependencies; Python 3 standard
library only. Subcommands:

  build OUTDIR --flite-align BIN [--shared-dir DIR] [--sets NAME,...] [--max-utts N]
      choose the sentences, synthesize every set, write the layout under OUTDIR/train/<set>/ and
      OUTDIR/heldout/<set>/, then run `check`.
  check OUTDIR
      format checks (fatal: headers, contiguous labels from 0 to the file's end, words on phone
      boundaries), label sanity figures (level in sil vs vowels, zero-crossing rate of
      fricatives, phone durations, per-phone segment and 10 ms frame counts) ->
      OUTDIR/label_checks.txt and OUTDIR/phone_counts.tsv; exits non-zero on a flag.

Everything is deterministic: the sentence order is a SHA-256 order of the sentences, the
per-utterance speaking conditions cycle through fixed grids, and sox runs without dither.
"""
import argparse
import array
import hashlib
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import wave

ARPABET = (
    "AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH "
    "UH UW V W Y Z ZH"
).split()
PHONES = ARPABET + ["sil"]

# Festival's "radio" phone set (flite's cmu_us phone set is the same) -> the 39 ARPAbet phones
# without stress plus sil. The 39 map to themselves (upper case). The rest:
#   pau, h#, brth (pauses, utterance edges, breath) -> sil
#   ax (schwa; CMUdict writes it AH0)              -> AH
#   ix (reduced i), axr (r-coloured schwa)         -> IH, ER
#   dx (flap), nx (nasal flap), hv (voiced h)      -> T, N, HH
#   el, em, en (syllabic l, m, n)                  -> L, M, N (one segment stays one segment)
# Only pau and ax actually occur in this corpus's output (label_checks.txt counts the raw names);
# any name not listed here stops the build.
RADIO_TO_ARPABET = {p.lower(): p for p in ARPABET}
RADIO_TO_ARPABET.update(
    {
        "pau": "sil",
        "h#": "sil",
        "brth": "sil",
        "ax": "AH",
        "ix": "IH",
        "axr": "ER",
        "dx": "T",
        "nx": "N",
        "hv": "HH",
        "el": "L",
        "em": "M",
        "en": "N",
    }
)

VOWELS = {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"}
SIBILANTS = {"S", "SH", "Z", "ZH"}
STOPS = {"P", "B", "T", "D", "K", "G"}
NASALS = {"M", "N", "NG"}

SAMPLE_RATE_HZ = 16000

# Sets: engine, voice, speaker, sex, accent, split, and the per-utterance conditions.
#   stretch   duration factor (>1 slower): flite duration_stretch; festival HTS "-r" = 1/stretch;
#             festival diphone Duration_Stretch
#   f0        target mean F0 in Hz (flite int_f0_target_mean, festival int_lr_params
#             target_f0_mean); 0 keeps the voice's own
#   resample  the waveform is played k times faster by resampling (sox speed k): F0 and formants
#             x k, all times / k; the labels are scaled by the measured length ratio. Used where
#             the synthesizer ignores the F0 target (flite rms, festival HTS).
# Conditions cycle: stretch fastest, then f0, then resample (every combination in turn).
SETS = [
    dict(name="flite-awb", split="train", engine="flite", voice="awb", speaker="flite_awb",
         sex="M", accent="Scottish (synthetic)", utts=330,
         stretch=[1.0, 0.85, 1.15, 1.3], f0=[0, 90, 105, 150], resample=[1.0]),
    dict(name="flite-rms", split="train", engine="flite", voice="rms", speaker="flite_rms",
         sex="M", accent="US (synthetic)", utts=330,
         stretch=[1.0, 0.85, 1.15, 1.3], f0=[0], resample=[1.0, 0.93, 1.08]),
    dict(name="flite-slt", split="train", engine="flite", voice="slt", speaker="flite_slt",
         sex="F", accent="US (synthetic)", utts=330,
         stretch=[1.0, 0.85, 1.15, 1.3], f0=[0, 150, 195, 220], resample=[1.0]),
    dict(name="festival-slt-hts", split="train", engine="festival",
         voice="cmu_us_slt_arctic_hts", speaker="festival_slt_hts", sex="F",
         accent="US (synthetic)", utts=330,
         stretch=[1.0, 0.85, 1.15, 1.3], f0=[0], resample=[1.0, 0.93, 1.08]),
    # Held out: never for training (kal and espeak-ng are independent test material).
    dict(name="flite-kal16", split="heldout", engine="flite", voice="kal16",
         speaker="flite_kal16", sex="M", accent="US (synthetic)", utts=55,
         stretch=[1.0, 0.9, 1.2], f0=[0, 90, 125], resample=[1.0]),
    dict(name="festival-kal-diphone", split="heldout", engine="festival", voice="kal_diphone",
         speaker="festival_kal_diphone", sex="M", accent="US (synthetic)", utts=55,
         stretch=[1.1, 0.95, 1.3], f0=[105, 90, 125], resample=[1.0]),
    # espeak-ng: stretch -> words per minute 175/stretch; f0 -> espeak's pitch 0-100 (50 default)
    dict(name="espeak-ng-en-us", split="heldout", engine="espeak-ng", voice="en-us",
         speaker="espeak_en_us", sex="M", accent="US (synthetic)", utts=55,
         stretch=[1.0, 0.85, 1.2], f0=[50, 35, 70], resample=[1.0]),
    dict(name="espeak-ng-en-us-f", split="heldout", engine="espeak-ng", voice="en-us+f1",
         speaker="espeak_en_us_f1", sex="F", accent="US (synthetic)", utts=55,
         stretch=[1.0, 0.85, 1.2], f0=[50, 35, 70], resample=[1.0]),
    # Split "extra": optional, built only when named in --sets, into extra/. Measured as a
    # fifth training voice in session 10 and not adopted (docs/lipsync-model.md, "A fifth
    # synthetic voice"). Appended last so that every set above keeps its sentences (plan_sets
    # takes consecutive runs of the pool in this order). ked is a diphone voice cut from one
    # real speaker's recordings (CSTR); it is not kal, which stays held out.
    dict(name="festival-ked-diphone", split="extra", engine="festival", voice="ked_diphone",
         needs=("/usr/share/festival/voices/english/ked_diphone", "festvox-kdlpc16k"),
         speaker="festival_ked_diphone", sex="M", accent="US (synthetic)", utts=330,
         stretch=[1.0, 0.85, 1.15, 1.3], f0=[100, 85, 125], resample=[1.0, 0.93, 1.08]),
]

# Sentences per utterance, cycled (mean 1.83): a mix of short and long utterances, with pauses
# between sentences inside the longer ones.
SENTENCES_PER_UTT = [2, 1, 3, 2, 2, 1]


def die(msg):
    print(f"corpus.py: {msg}", file=sys.stderr)
    sys.exit(1)


# ---------------------------------------------------------------- text

def norm_key(text):
    return " ".join(re.findall(r"[a-z']+", text.lower()))


PLAIN = re.compile(r"^[A-Za-z][A-Za-z ,;:'\-]*[A-Za-z.!?]$")


def wordnet_examples(wordnet_dir):
    """The usage examples of WordNet 3.0 (the quoted strings after '|' in data.*)."""
    for pos in ("noun", "verb", "adj", "adv"):
        path = os.path.join(wordnet_dir, f"data.{pos}")
        with open(path, encoding="latin-1") as f:
            for line in f:
                if line.startswith("  "):  # licence header
                    continue
                parts = line.rstrip("\n").split(" | ", 1)
                if len(parts) == 2:
                    yield from (q.strip() for q in re.findall(r'"([^"]+)"', parts[1]))


def plain_sentence(s):
    """6-20 words of plain letters and light punctuation, no acronyms or lone letters."""
    if not PLAIN.match(s) or "--" in s or "''" in s:
        return False
    words = s.split()
    if not 6 <= len(words) <= 20:
        return False
    for w in words:
        core = w.strip(",;:.!?'-")
        if not core or (sum(c.isupper() for c in core) >= 2):
            return False
        if len(core) == 1 and core.lower() not in ("a", "i"):
            return False
        if core.startswith("'") or core.endswith("'"):
            return False
    return True


def shared_texts(shared_dir):
    texts = []
    if shared_dir and os.path.isdir(shared_dir):
        for root, _dirs, files in os.walk(shared_dir):
            if "metadata.tsv" in files:
                with open(os.path.join(root, "metadata.tsv"), encoding="utf-8") as f:
                    header = f.readline().rstrip("\n").split("\t")
                    col = header.index("text")
                    for line in f:
                        cols = line.rstrip("\n").split("\t")
                        if len(cols) > col:
                            texts.append(cols[col])
    return texts


def shingles(key, n=5):
    w = key.split()
    return {" ".join(w[i:i + n]) for i in range(len(w) - n + 1)}


# SHA-256 of the normalized WordNet examples that share a 5-word run with a text of
# ../shared/data/speech (79 texts when this was written: 9 contain "at the end of the", one "is
# said to be the"). Always excluded, so a clone without ../shared builds the same corpus; when
# the shared set is present, any further overlap is excluded too (and reported).
KNOWN_SHARED_OVERLAPS = {
    "70ce76b581728073c608aa46c284c82914162d9690b43341d1d41f83be2cfd2d",
    "1d5bfea0a7852addfa91e5114fd1446fda9e2d64fe0aedabbe30ca58cc4fe526",
    "add2cfc7aa8be5eaf8f6a72d86a4f7d3edb7c2c0950c0803072681d8c63486c3",
    "4f20d8536955ff17e38bcc834c858500e88c308d2db404903529cd5fbf0b0bb1",
    "c0eec00657b4e0212481e6ad55550b9a6468e3fcd5ab5327632c85b121701980",
    "3424dde97effa1842e6ebafd163c49ff41128a9a97d4b023d54fe317faf92050",
    "6f70663909dfc72fe3da3fb83e2d38fb9f99b9769c7c6dd2f01a708631e14e8c",
    "2de4505b429be4f91cf9fdea42f6b488a80184406c387dc50227a0957fbbb150",
    "dc14bbd868a811421f67c5eaf3405023b48ac8623ebfd6bb36d2af5168b15371",
    "7df683eb5f6f42d8d8bc9d1ad8c568111612dac35b144c5618cd998b9929a2b0",
}


def sentence_pool(wordnet_dir, shared_dir):
    """WordNet examples, deduplicated, minus any sharing a 5-word run (or the whole text) with a
    shared-set text; in SHA-256 order of their normalized text."""
    banned = set()
    banned_whole = set()
    shared = shared_texts(shared_dir)
    for t in shared:
        k = norm_key(t)
        banned |= shingles(k)
        banned_whole.add(k)
    seen = {}
    n_raw = n_plain = n_overlap = n_new = 0
    for s in wordnet_examples(wordnet_dir):
        n_raw += 1
        if not plain_sentence(s):
            continue
        n_plain += 1
        k = norm_key(s)
        if k in seen:
            continue
        digest = hashlib.sha256(k.encode()).hexdigest()
        overlaps = k in banned_whole or shingles(k) & banned or any(k in b for b in banned_whole)
        if overlaps or digest in KNOWN_SHARED_OVERLAPS:
            n_overlap += 1
            if overlaps and digest not in KNOWN_SHARED_OVERLAPS:
                n_new += 1
            continue
        seen[k] = s
    order = sorted(seen, key=lambda k: hashlib.sha256(k.encode()).hexdigest())
    if n_new:
        print(f"corpus.py: {n_new} more WordNet examples overlap the shared texts than "
              "KNOWN_SHARED_OVERLAPS lists: excluded, so the corpus differs from the documented "
              "one", file=sys.stderr)
    stats = dict(examples=n_raw, plain=n_plain, unique=len(seen), excluded_overlap=n_overlap,
                 shared_texts=len(shared))
    return [seen[k] for k in order], stats


def sentence_text(s):
    s = s[0].upper() + s[1:]
    if s[-1] not in ".!?":
        s += "."
    return s


def plan_sets(pool, sets):
    """Utterance plans for every set: consecutive, disjoint runs of the pool."""
    plans = {}
    pos = 0
    for st in sets:
        utts = []
        for i in range(st["utts"]):
            n = SENTENCES_PER_UTT[i % len(SENTENCES_PER_UTT)]
            if pos + n > len(pool):
                die("sentence pool exhausted")
            text = " ".join(sentence_text(s) for s in pool[pos:pos + n])
            pos += n
            ns, nf = len(st["stretch"]), len(st["f0"])
            cond = dict(
                stretch=st["stretch"][i % ns],
                f0=st["f0"][(i // ns) % nf],
                resample=st["resample"][(i // (ns * nf)) % len(st["resample"])],
            )
            utts.append(dict(utt=f"{st['speaker']}_{i + 1:04d}", text=text, **cond))
        plans[st["name"]] = utts
    return plans, pos


# ---------------------------------------------------------------- synthesis

def scm_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


FESTIVAL_HELPERS = r"""
(define (corpus_write_timings u base)
  "Segment ends and word spans of utterance u, as the synthesizer realised them."
  (let ((fd (fopen (string-append base ".seg") "w")))
    (mapcar (lambda (s) (format fd "%f\t%s\n" (item.feat s "end") (item.name s)))
            (utt.relation.items u 'Segment))
    (fclose fd))
  (let ((fd (fopen (string-append base ".wrd") "w")))
    (mapcar
     (lambda (w)
       (let ((e (item.feat w "R:SylStructure.daughtern.daughtern.R:Segment.end")))
         (if (> e 0)
             (format fd "%f\t%f\t%s\n"
                     (item.feat w "R:SylStructure.daughter1.daughter1.R:Segment.p.end")
                     e (item.name w)))))
     (utt.relation.items u 'Word))
    (fclose fd)))
"""


def synth_festival(st, utts, rawdir):
    lines = [FESTIVAL_HELPERS, f"(voice_{st['voice']})"]
    hts = st["voice"].endswith("_hts")
    if hts:
        lines.append(f"(set! corpus_hts_base {st['voice']}::hts_engine_params)")
    for u in utts:
        if hts:
            # hts_engine "-r": speech speed rate (>1 faster); festival takes the realised state
            # durations back into the Segment relation.
            rate = 1.0 / u["stretch"]
            lines.append(
                f"(set! hts_engine_params (append corpus_hts_base (list (list \"-r\" {rate:.6f}))))"
            )
        else:
            lines.append(f"(Parameter.set 'Duration_Stretch {u['stretch']})")
            if u["f0"] > 0:
                lines.append(
                    f"(set! int_lr_params '((target_f0_mean {u['f0']}) (target_f0_std 14) "
                    "(model_f0_mean 170) (model_f0_std 34)))"
                )
        base = os.path.join(rawdir, u["utt"])
        lines.append(f"(set! u (utt.synth (Utterance Text {scm_string(u['text'])})))")
        lines.append(f"(utt.save.wave u {scm_string(base + '.wav')} 'riff)")
        lines.append(f"(corpus_write_timings u {scm_string(base)})")
    script = os.path.join(rawdir, "synth.scm")
    with open(script, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    subprocess.run(["festival", "-b", script], check=True, stdout=subprocess.DEVNULL)


def synth_flite(st, utts, rawdir, flite_align):
    jobs = os.path.join(rawdir, "jobs.tsv")
    with open(jobs, "w", encoding="utf-8") as f:
        for u in utts:
            f.write(f"{u['utt']}\t{u['stretch']}\t{u['f0']}\t{u['text']}\n")
    subprocess.run([flite_align, st["voice"], jobs, rawdir], check=True)


# espeak-ng (en-us) phoneme mnemonics -> radio/ARPAbet names (lower case; see RADIO_TO_ARPABET),
# with the share of the phoneme's span each part gets. Every boundary between espeak phonemes is
# the synthesizer's own (the sample count at its phoneme event); the only inferred boundaries are
# the midpoints inside the composite vowel+r phonemes (A@ O@ o@ e@ i@ i@3 U@ aI@ aI3) and the
# syllabic l (@L), which ARPAbet writes as two phones. label_checks.txt counts them.
ESPEAK_TO_RADIO = {
    "_": [("pau", 1)], "_:": [("pau", 1)], "_!": [("pau", 1)], "_^_": [("pau", 1)],
    "||": [("pau", 1)], "|": [("pau", 1)],
    "@": [("ah", 1)], "@2": [("ah", 1)], "@-": [("ah", 1)], "V": [("ah", 1)],
    "a#": [("ah", 1)], "a": [("ae", 1)], "aa": [("ae", 1)], "0": [("aa", 1)],
    "A:": [("aa", 1)], "O:": [("ao", 1)], "O2": [("ao", 1)], "O": [("ao", 1)],
    "E": [("eh", 1)], "3": [("er", 1)], "3:": [("er", 1)], "eI": [("ey", 1)],
    "I": [("ih", 1)], "I2": [("ih", 1)], "I#": [("ih", 1)], "i": [("iy", 1)],
    "i:": [("iy", 1)], "oU": [("ow", 1)], "OI": [("oy", 1)], "U": [("uh", 1)],
    "u:": [("uw", 1)], "aI": [("ay", 1)], "aU": [("aw", 1)],
    "A@": [("aa", 0.5), ("r", 0.5)], "O@": [("ao", 0.5), ("r", 0.5)],
    "o@": [("ao", 0.5), ("r", 0.5)], "e@": [("eh", 0.5), ("r", 0.5)],
    "i@": [("ih", 0.5), ("r", 0.5)], "i@3": [("ih", 0.5), ("r", 0.5)],
    "U@": [("uh", 0.5), ("r", 0.5)], "aI@": [("ay", 0.5), ("er", 0.5)],
    "aI3": [("ay", 0.5), ("er", 0.5)], "@L": [("ah", 0.5), ("l", 0.5)],
    "p": [("p", 1)], "b": [("b", 1)], "t": [("t", 1)], "t#": [("t", 1)], "t2": [("t", 1)],
    "?": [("t", 1)], "d": [("d", 1)], "k": [("k", 1)], "g": [("g", 1)],
    "tS": [("ch", 1)], "dZ": [("jh", 1)], "f": [("f", 1)], "v": [("v", 1)],
    "T": [("th", 1)], "D": [("dh", 1)], "s": [("s", 1)], "z": [("z", 1)],
    "S": [("sh", 1)], "Z": [("zh", 1)], "h": [("hh", 1)], "m": [("m", 1)],
    "n": [("n", 1)], "n-": [("n", 1)], "N": [("ng", 1)], "l": [("l", 1)],
    "r": [("r", 1)], "r-": [("r", 1)], "w": [("w", 1)], "j": [("y", 1)],
    # ';' is espeak's palatal glide linking a vowel to a vowel-initial word ("the_hour"):
    # voiced, about as loud as the vowels around it.
    ";": [("y", 1)],
}
PAU = [("pau", 1)]


def synth_espeak(st, utts, rawdir, espeak_counts):
    """espeak-ng through its C API (libespeak-ng.so.1): synchronous synthesis with phoneme and
    word events; a phoneme starts at the event's sample count and ends where the next starts."""
    import ctypes as C

    class EventId(C.Union):
        _fields_ = [("number", C.c_int), ("name", C.c_char_p), ("string", C.c_char * 8)]

    class Event(C.Structure):  # espeak_EVENT, speak_lib.h
        _fields_ = [("type", C.c_int), ("unique_identifier", C.c_uint),
                    ("text_position", C.c_int), ("length", C.c_int),
                    ("audio_position", C.c_int), ("sample", C.c_int),
                    ("user_data", C.c_void_p), ("id", EventId)]

    EVENT_WORD, EVENT_PHONEME = 1, 7
    callback_t = C.CFUNCTYPE(C.c_int, C.POINTER(C.c_short), C.c_int, C.POINTER(Event))
    lib = C.CDLL("libespeak-ng.so.1")
    pcm = array.array("h")
    events = []

    def on_audio(wav, n, ev):
        if wav and n > 0:
            pcm.frombytes(C.string_at(wav, 2 * n))
        i = 0
        while ev[i].type != 0:
            e = ev[i]
            if e.type == EVENT_PHONEME:
                events.append(("ph", e.sample, e.id.string.decode("ascii")))
            elif e.type == EVENT_WORD:
                events.append(("word", e.sample, (e.text_position, e.length)))
            i += 1
        return 0

    callback = callback_t(on_audio)
    # AUDIO_OUTPUT_SYNCHRONOUS = 2; espeakINITIALIZE_PHONEME_EVENTS = 1
    rate_hz = lib.espeak_Initialize(2, 0, None, 1)
    if rate_hz <= 0:
        die("espeak-ng: initialisation failed")
    lib.espeak_SetSynthCallback(callback)
    if lib.espeak_SetVoiceByName(st["voice"].encode()) != 0:
        die(f"espeak-ng: no voice {st['voice']}")
    ESPEAK_RATE, ESPEAK_PITCH = 1, 3
    for u in utts:
        del pcm[:]
        events.clear()
        lib.espeak_SetParameter(ESPEAK_RATE, int(round(175 / u["stretch"])), 0)
        lib.espeak_SetParameter(ESPEAK_PITCH, int(u["f0"]) if u["f0"] > 0 else 50, 0)
        text = u["text"].encode("ascii")
        # POS_CHARACTER = 1; text_position counts characters from 1
        lib.espeak_Synth(text, len(text) + 1, 0, 1, 0, 0, None, None)
        lib.espeak_Synchronize()
        phones = [(smp, name) for kind, smp, name in events if kind == "ph"]
        n_samples = len(pcm)
        segs = []  # (end_s, radio name)
        if phones and phones[0][0] > 0:
            segs.append((phones[0][0] / rate_hz, "pau"))
        for k, (smp, name) in enumerate(phones):
            end = phones[k + 1][0] if k + 1 < len(phones) else n_samples
            if end <= smp:
                continue
            if name not in ESPEAK_TO_RADIO:
                die(f"espeak-ng {u['utt']}: unmapped phoneme '{name}'")
            espeak_counts[name] = espeak_counts.get(name, 0) + 1
            parts = ESPEAK_TO_RADIO[name]
            nxt_name = phones[k + 1][1] if k + 1 < len(phones) else ""
            if len(parts) == 2 and parts[1][0] == "r" and nxt_name in ("r", "r-"):
                # "wearied" is w i@ r i d: the r that follows is espeak's own, so the
                # composite is only its vowel here (no R R, no inferred boundary)
                parts = [(parts[0][0], 1)]
                espeak_counts[name + "+r"] = espeak_counts.get(name + "+r", 0) + 1
            t = smp
            for part, share in parts:
                t = t + share * (end - smp)
                segs.append((t / rate_hz, part))
        base = os.path.join(rawdir, u["utt"])
        with open(base + ".seg", "w", encoding="utf-8") as f:
            f.writelines(f"{e:.6f}\t{p}\n" for e, p in segs)
        # Words: from a word's first phoneme to the start of the next word or pause.
        starts = [smp for _k, smp, _n in events if _k == "ph"]
        names = [n for _k, _s, n in events if _k == "ph"]
        with open(base + ".wrd", "w", encoding="utf-8") as f:
            for k, (kind, smp, val) in enumerate(events):
                if kind != "word":
                    continue
                pos, length = val
                word = u["text"][pos - 1:pos - 1 + length]
                first = next((i for i, (s0, n0) in enumerate(zip(starts, names))
                              if s0 >= smp and ESPEAK_TO_RADIO.get(n0, PAU)[0][0] != "pau"), None)
                if first is None:
                    continue
                nxt = next((e[1] for e in events[k + 1:] if e[0] == "word"), n_samples)
                stop = next((s0 for s0, n0 in zip(starts[first + 1:], names[first + 1:])
                             if s0 >= nxt or ESPEAK_TO_RADIO.get(n0, PAU)[0][0] == "pau"),
                            n_samples)
                f.write(f"{starts[first] / rate_hz:.6f}\t{stop / rate_hz:.6f}\t{word}\n")
        with wave.open(base + ".wav", "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate_hz)
            w.writeframes(pcm.tobytes() if sys.byteorder == "little" else _swapped(pcm))


def _swapped(pcm):
    b = array.array("h", pcm)
    b.byteswap()
    return b.tobytes()


# ---------------------------------------------------------------- layout

def wav_duration_s(path):
    with wave.open(path, "rb") as w:
        return w.getnframes() / w.getframerate()


def samples_to_ms(n_samples, rate_hz):
    """Whole milliseconds, half up, in integers (no float ties)."""
    return (n_samples * 1000 + rate_hz // 2) // rate_hz


def wav_ms(path):
    with wave.open(path, "rb") as w:
        return samples_to_ms(w.getnframes(), w.getframerate())


def read_segments(path):
    segs = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            end, name = line.rstrip("\n").split("\t")
            segs.append((float(end), name))
    return segs


def read_words(path):
    words = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            start, end, name = line.rstrip("\n").split("\t")
            words.append((float(start), float(end), name))
    return words


class LabelError(Exception):
    pass


def build_alignment(segs, scale, dur_ms, raw_counts):
    """(start_ms, end_ms, phone) rows, contiguous from 0 to the file's duration.

    Times are the synthesizer's segment ends x scale (the resampling ratio), rounded to 1 ms.
    The last label is made to end at the file's end: clustergen waves stop at the last whole
    5 ms frame, flite's diphone wave stops at its last pitch mark inside the final pause, and
    festival's diphone wave runs a few ms past its last target. Only a pause may be cut or
    extended this way; a phone that would be cut by more than 6 ms is an error.
    """
    rows = []
    start = 0
    for end_s, name in segs:
        raw_counts[name] = raw_counts.get(name, 0) + 1
        if name not in RADIO_TO_ARPABET:
            raise LabelError(f"unknown phone '{name}'")
        phone = RADIO_TO_ARPABET[name]
        end = round(end_s * scale * 1000)
        if phone != "sil" and end > dur_ms + 6:
            raise LabelError(f"phone {phone} ends at {end} ms, after the wave ({dur_ms} ms)")
        end = min(end, dur_ms)
        if end <= start:
            continue  # shorter than the 1 ms resolution, or after the wave's end (a pause)
        if rows and rows[-1][2] == phone == "sil":
            rows[-1] = (rows[-1][0], end, "sil")
        else:
            rows.append((start, end, phone))
        start = end
    if start < dur_ms:
        if rows and rows[-1][2] == "sil":
            rows[-1] = (rows[-1][0], dur_ms, "sil")
        else:
            rows.append((start, dur_ms, "sil"))
    return rows, dur_ms


def build_words(words, scale, dur_ms):
    rows = []
    for start_s, end_s, name in words:
        start = min(round(start_s * scale * 1000), dur_ms)
        end = min(round(end_s * scale * 1000), dur_ms)
        word = "".join(c for c in name.lower() if c.isalpha() or c == "'")
        if end > start and word:
            rows.append((start, end, word))
    return rows


def ms(t):
    return f"{t // 1000}.{t % 1000:03d}"


def write_text_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    os.replace(tmp, path)


def finish_set(st, utts, rawdir, setdir, raw_counts):
    os.makedirs(os.path.join(setdir, "wav"), exist_ok=True)
    os.makedirs(os.path.join(setdir, "align"), exist_ok=True)
    meta = ["utt\tspeaker\tsex\taccent\tduration_s\tsuggested_split\ttext"]
    conds = ["utt\tduration_stretch\tf0_target_hz\tresample_factor\tsynth_end_minus_wave_ms"]
    split = "train" if st["split"] in ("train", "extra") else "test"
    for u in utts:
        raw_wav = os.path.join(rawdir, u["utt"] + ".wav")
        out_wav = os.path.join(setdir, "wav", u["utt"] + ".wav")
        tmp_wav = out_wav + ".tmp.wav"
        cmd = ["sox", "-D", "-R", raw_wav, "-r", str(SAMPLE_RATE_HZ), "-b", "16", "-c", "1",
               "-e", "signed-integer", tmp_wav]
        if u["resample"] != 1.0:
            cmd += ["speed", str(u["resample"])]
        subprocess.run(cmd, check=True)
        os.replace(tmp_wav, out_wav)
        raw_dur = wav_duration_s(raw_wav)
        dur = wav_duration_s(out_wav)
        scale = dur / raw_dur
        segs = read_segments(os.path.join(rawdir, u["utt"] + ".seg"))
        try:
            dur_ms = wav_ms(out_wav)
            rows, dur_ms = build_alignment(segs, scale, dur_ms, raw_counts)
        except LabelError as e:
            die(f"{st['name']} {u['utt']}: {e}")
        words = build_words(read_words(os.path.join(rawdir, u["utt"] + ".wrd")), scale, dur_ms)
        write_text_atomic(
            os.path.join(setdir, "align", u["utt"] + ".tsv"),
            "start_s\tend_s\tphone\n" + "".join(f"{ms(a)}\t{ms(b)}\t{p}\n" for a, b, p in rows),
        )
        write_text_atomic(
            os.path.join(setdir, "align", u["utt"] + ".words.tsv"),
            "start_s\tend_s\tword\n" + "".join(f"{ms(a)}\t{ms(b)}\t{w}\n" for a, b, w in words),
        )
        meta.append(f"{u['utt']}\t{st['speaker']}\t{st['sex']}\t{st['accent']}\t{ms(dur_ms)}"
                    f"\t{split}\t{u['text']}")
        synth_end = round(segs[-1][0] * scale * 1000)
        conds.append(f"{u['utt']}\t{u['stretch']}\t{u['f0']}\t{u['resample']}"
                     f"\t{synth_end - dur_ms}")
    write_text_atomic(os.path.join(setdir, "metadata.tsv"), "\n".join(meta) + "\n")
    write_text_atomic(os.path.join(setdir, "conditions.tsv"), "\n".join(conds) + "\n")


LICENSES = {
    "flite": (
        "flite 2.2 (Debian packages flite, libflite1), Language Technologies Institute, "
        "Carnegie Mellon University, Copyright (c) 1999-2001 (voices cmu_us_awb, cmu_us_rms, "
        "cmu_us_slt: clustergen voices built from the CMU ARCTIC databases; cmu_us_kal16: "
        "diphone voice). Licence: permission to use and distribute without restriction (use, "
        "copy, modify, merge, publish, distribute, sublicense, sell), provided the copyright "
        "notice is kept, modifications are marked, the authors' names are not deleted nor used "
        "to endorse products; no warranty (/usr/share/doc/libflite1/copyright, 'All other "
        "files')."
    ),
    "cmu_us_slt_arctic_hts": (
        "festival 2.5 (Debian package festival) with festvox-us-slt-hts: cmu_us_slt_arctic_hts, "
        "Copyright 2003 Carnegie Mellon University and 2001-2010 Nagoya Institute of "
        "Technology. Licences EST-2003 / EST-2000 (use, copy, modify and licence for any "
        "purpose without fee; keep the notice, mark modifications, keep the authors' names) and "
        "BSD-3-clause (/usr/share/doc/festvox-us-slt-hts/copyright)."
    ),
    "espeak-ng": (
        "espeak-ng 1.51 (Debian packages espeak-ng, libespeak-ng1, espeak-ng-data), its own "
        "formant synthesizer and en-us voice (+f1: its first female variant), Copyright "
        "Jonathan Duddington, Reece H. Dunn and others. Licence of the program and data: "
        "GPL-3+ (/usr/share/doc/espeak-ng/copyright); the speech it outputs is program "
        "output, not a copy of the program."
    ),
    "ked_diphone": (
        "festival 2.5 with festvox-kdlpc16k: ked_diphone, Centre for Speech Technology "
        "Research, University of Edinburgh, Copyright (c) 1997. Licence: use and distribute "
        "without restriction, keep the notice, mark modifications, keep the authors' names, do "
        "not use them to endorse products (/usr/share/doc/festvox-kdlpc16k/copyright)."
    ),
    "kal_diphone": (
        "festival 2.5 with festvox-kallpc16k: kal_diphone, Alan W Black and Kevin Lenzo, "
        "Copyright (c) 1998 (with a file Copyright CSTR, University of Edinburgh). Licence: "
        "use and distribute without restriction, keep the notice, mark modifications, keep the "
        "authors' names, do not use them to endorse products "
        "(/usr/share/doc/festvox-kallpc16k/copyright)."
    ),
}


def write_license(st, setdir, pool_stats, wordnet_dir):
    key = st["engine"] if st["engine"] in ("flite", "espeak-ng") else st["voice"]
    use = {
        "train": "TRAINING material.",
        "extra": "Optional training material (not in the default training corpus).",
        "heldout": "HELD-OUT TEST material: never train on it.",
    }[st["split"]]
    text = f"""SET
  {st['name']}: synthetic speech, speaker {st['speaker']} ({st['sex']}, {st['accent']}). {use}
  Made by scripts/make_training_corpus.sh in the lpvox repository (deterministic; rerun it to
  rebuild this folder). Per-utterance speaking conditions are in conditions.tsv.

VOICE
  {LICENSES[key]}

TEXT
  Usage examples of WordNet 3.0 (Debian package wordnet-base, {wordnet_dir}/data.*), joined 1-3
  to an utterance. WordNet 3.0 Copyright 2006 by Princeton University. All rights reserved.
  Licence: permission to use, copy, modify and distribute for any purpose and without fee, with
  the copyright notice, statements and disclaimer kept (see
  /usr/share/doc/wordnet-base/copyright). THE DATABASE IS PROVIDED "AS IS" AND PRINCETON
  UNIVERSITY MAKES NO REPRESENTATIONS OR WARRANTIES, EXPRESS OR IMPLIED.
  Selection: {pool_stats['examples']} examples; {pool_stats['plain']} of 6-20 plain words;
  {pool_stats['unique']} distinct after removing {pool_stats['excluded_overlap']} that share a
  5-word run with a text of lpvox's shared speech set (../shared/data/speech; listed in
  KNOWN_SHARED_OVERLAPS in scripts/corpus/corpus.py); taken in SHA-256 order, a disjoint run
  for every set, so no sentence is in two sets.

LABELS
  align/<utt>.tsv: the synthesizer's own segment end times (flite: the Segment relation after
  synthesis; festival: the same, which for HTS holds the realised state durations), scaled by the
  resampling ratio, rounded to 1 ms, contiguous from 0 to the file's end; festival/flite radio
  phones mapped to ARPAbet (pau->sil, ax->AH; see scripts/corpus/corpus.py).
  align/<utt>.words.tsv: word spans from the same utterance (first to last phone of each word).
"""
    write_text_atomic(os.path.join(setdir, "LICENSE-or-SOURCE.txt"), text)


# ---------------------------------------------------------------- checks

def read_tsv_rows(path):
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split("\t")
        rows = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    return header, rows


def read_pcm(path):
    with wave.open(path, "rb") as w:
        if (w.getnchannels(), w.getsampwidth(), w.getframerate()) != (1, 2, SAMPLE_RATE_HZ):
            raise LabelError(f"{path}: not 16 kHz 16-bit mono")
        data = array.array("h")
        data.frombytes(w.readframes(w.getnframes()))
    if sys.byteorder == "big":
        data.byteswap()
    return data


def frame_features(x, hop):
    """Per 10 ms frame: level in dB re full scale, zero crossings per second."""
    out = []
    for i in range(len(x) // hop):
        seg = x[i * hop:(i + 1) * hop]
        energy = sum(v * v for v in seg) / hop
        level_db = 10 * math.log10(energy / 32768.0 ** 2 + 1e-12)
        zc = sum(1 for a, b in zip(seg, seg[1:]) if (a >= 0) != (b >= 0))
        out.append((level_db, zc * SAMPLE_RATE_HZ / hop))
    return out


def percentile(sorted_vals, q):
    if not sorted_vals:
        return float("nan")
    i = min(len(sorted_vals) - 1, max(0, round(q * (len(sorted_vals) - 1))))
    return sorted_vals[i]


def mean(v):
    return sum(v) / len(v) if v else float("nan")


def check_set(setdir):
    """Format checks (fatal) and the sanity figures of one set."""
    header, meta = read_tsv_rows(os.path.join(setdir, "metadata.tsv"))
    if header != ["utt", "speaker", "sex", "accent", "duration_s", "suggested_split", "text"]:
        raise LabelError(f"{setdir}: metadata header {header}")
    hop = SAMPLE_RATE_HZ // 100
    seg_counts = {p: 0 for p in PHONES}
    frame_counts = {p: 0 for p in PHONES}
    durs = {}
    level = {"sil_edge": [], "sil_inner": [], "vowel": [], "sibilant": [], "f_th": [],
             "v_dh": [], "stop": [], "nasal": []}
    zcr = {k: [] for k in level}
    per_file_gap = []
    no_pause_files = 0
    phone_level, phone_zcr = {}, {}
    total_s = 0.0
    n_words = 0
    for row in meta:
        utt, dur_s = row[0], float(row[4])
        x = read_pcm(os.path.join(setdir, "wav", utt + ".wav"))
        n_ms = samples_to_ms(len(x), SAMPLE_RATE_HZ)
        h, rows = read_tsv_rows(os.path.join(setdir, "align", utt + ".tsv"))
        if h != ["start_s", "end_s", "phone"]:
            raise LabelError(f"{utt}: align header {h}")
        spans = [(round(float(a) * 1000), round(float(b) * 1000), p) for a, b, p in rows]
        if spans[0][0] != 0 or spans[-1][1] != n_ms or round(dur_s * 1000) != n_ms:
            raise LabelError(f"{utt}: labels {spans[0][0]}-{spans[-1][1]} ms, wave {n_ms} ms")
        for (a, b, p), nxt in zip(spans, spans[1:] + [None]):
            if p not in seg_counts or b <= a or (nxt and nxt[0] != b):
                raise LabelError(f"{utt}: bad label row {a} {b} {p}")
        hw, wrows = read_tsv_rows(os.path.join(setdir, "align", utt + ".words.tsv"))
        if hw != ["start_s", "end_s", "word"] or not wrows:
            raise LabelError(f"{utt}: words file")
        # every word starts and ends on a phone boundary, in order, and covers no pause
        bounds = {a for a, _b, _p in spans} | {spans[-1][1]}
        prev_end = 0
        for a, b, w in wrows:
            a, b = round(float(a) * 1000), round(float(b) * 1000)
            if a not in bounds or b not in bounds or a < prev_end or b <= a:
                raise LabelError(f"{utt}: word {w} {a}-{b} ms is off the phone boundaries")
            if any(p == "sil" and a <= pa and pb <= b for pa, pb, p in spans):
                raise LabelError(f"{utt}: word {w} {a}-{b} ms spans a pause")
            prev_end = b
        n_words += len(wrows)
        total_s += dur_s
        feats = frame_features(x, hop)
        frame_phone = []
        j = 0
        for i in range(len(feats)):
            centre_ms = i * 10 + 5
            while spans[j][1] <= centre_ms:
                j += 1
            # whole: the frame lies inside the label (level and zero-crossing figures use only
            # these, so a 10 ms frame straddling a boundary does not blur them)
            whole = spans[j][0] <= i * 10 and (i + 1) * 10 <= spans[j][1]
            frame_phone.append((j, spans[j][2], whole))
        for k, (a, b, p) in enumerate(spans):
            seg_counts[p] += 1
            durs.setdefault(p, []).append(b - a)
        vowel_db, sil_db = [], []
        for i, (k, p, whole) in enumerate(frame_phone):
            frame_counts[p] += 1
            if not whole:
                continue
            phone_level.setdefault(p, []).append(feats[i][0])
            phone_zcr.setdefault(p, []).append(feats[i][1])
            if p == "sil":
                cls = "sil_edge" if k in (0, len(spans) - 1) else "sil_inner"
            elif p in VOWELS:
                cls = "vowel"
            elif p in SIBILANTS:
                cls = "sibilant"
            elif p in ("F", "TH"):
                cls = "f_th"
            elif p in ("V", "DH"):
                cls = "v_dh"
            elif p in STOPS:
                cls = "stop"
            elif p in NASALS:
                cls = "nasal"
            else:
                continue
            level[cls].append(feats[i][0])
            zcr[cls].append(feats[i][1])
            if cls == "vowel":
                vowel_db.append(feats[i][0])
            elif p == "sil":
                sil_db.append(feats[i][0])
        if vowel_db and sil_db:
            per_file_gap.append(mean(vowel_db) - mean(sil_db))
        else:
            no_pause_files += 1
    return dict(files=len(meta), total_s=total_s, no_pause_files=no_pause_files, words=n_words,
                seg_counts=seg_counts, frame_counts=frame_counts, durs=durs, level=level, zcr=zcr,
                phone_level=phone_level, phone_zcr=phone_zcr,
                per_file_gap=sorted(per_file_gap))


def set_dirs(outdir):
    found = []
    for split in ("train", "heldout", "extra"):
        d = os.path.join(outdir, split)
        if os.path.isdir(d):
            found += [(split, n, os.path.join(d, n)) for n in sorted(os.listdir(d))
                      if os.path.isfile(os.path.join(d, n, "metadata.tsv"))]
    return found


def run_checks(outdir, raw_counts=None, espeak_counts=None):
    lines = []
    counts_tsv = ["set\tphone\tsegments\tframes_10ms"]
    n_flags = 0
    for split, name, d in set_dirs(outdir):
        r = check_set(d)
        lines.append(f"== {split}/{name}: {r['files']} files, {r['total_s'] / 60:.2f} min, "
                     f"{r['words']} words, {sum(r['seg_counts'].values())} phone segments")
        lines.append("  class     whole_frames  level_dB(mean)  zcr_per_s(mean)")
        for cls in r["level"]:
            lv, zc = r["level"][cls], r["zcr"][cls]
            lines.append(f"  {cls:<15} {len(lv):7d}  {mean(lv):14.1f}  {mean(zc):15.0f}")
        g = r["per_file_gap"]
        lines.append(f"  per-file vowel minus sil level, dB: min {g[0]:.1f}, median "
                     f"{percentile(g, 0.5):.1f}, max {g[-1]:.1f} ({r['no_pause_files']} files "
                     "without a whole 10 ms frame of sil)")
        lines.append("  phone  duration_ms median (5th-95th pct)  segments  frames_10ms  level_dB"
                     "  zcr_per_s  (frames_10ms: frame centres in the label, as the scorer's "
                     "grid; level and zcr: whole frames only)")
        missing = []
        for p in PHONES:
            dd = sorted(r["durs"].get(p, []))
            if not dd:
                missing.append(p)
            lines.append(f"    {p:<4} {percentile(dd, 0.5):11.0f} ({percentile(dd, 0.05):4.0f}-"
                         f"{percentile(dd, 0.95):4.0f})  {r['seg_counts'][p]:15d}  "
                         f"{r['frame_counts'][p]:11d}  {mean(r['phone_level'].get(p, [])):8.1f}"
                         f"  {mean(r['phone_zcr'].get(p, [])):9.0f}")
            counts_tsv.append(f"{name}\t{p}\t{r['seg_counts'][p]}\t{r['frame_counts'][p]}")
        lines.append(f"  phones never seen: {' '.join(missing) if missing else 'none'}")
        # Flags: a label set whose pauses are not quiet, or whose sibilants are not noisy,
        # is misaligned. (Vowel zero-crossing rates run from ~600/s for the male voices to
        # ~2500/s for espeak's female variants, whose vowels carry breath noise: hence 2x.)
        flags = []
        if g[0] < 20:
            flags.append(f"a file's sil is only {g[0]:.1f} dB below its vowels")
        if mean(r["zcr"]["sibilant"]) < 2 * mean(r["zcr"]["vowel"]):
            flags.append("sibilant zero-crossing rate under 2x the vowels'")
        if mean(r["level"]["sil_inner"]) > mean(r["level"]["vowel"]) - 20:
            flags.append("inner pauses within 20 dB of the vowels")
        lines.append("  FLAGS: " + ("; ".join(flags) if flags else "none"))
        n_flags += len(flags)
    if raw_counts:
        lines.append("== synthesizer phone names seen (before mapping): " +
                     " ".join(f"{k}:{v}" for k, v in sorted(raw_counts.items())))
    if espeak_counts:
        plus_r = {k[:-2]: v for k, v in espeak_counts.items() if k.endswith("+r")}
        base = {k: v for k, v in espeak_counts.items() if not k.endswith("+r")}
        total = sum(base.values())
        split = sum(v - plus_r.get(k, 0) for k, v in base.items()
                    if len(ESPEAK_TO_RADIO[k]) > 1)
        lines.append(f"== espeak-ng phonemes seen: {total}, of which {split} "
                     f"({100 * split / total:.1f} %) composite, split at their midpoint (name+r: "
                     "kept whole before espeak's own r): " +
                     " ".join(f"{k}:{v}" for k, v in sorted(espeak_counts.items())))
    write_text_atomic(os.path.join(outdir, "label_checks.txt"), "\n".join(lines) + "\n")
    write_text_atomic(os.path.join(outdir, "phone_counts.tsv"), "\n".join(counts_tsv) + "\n")
    print("\n".join(lines))
    if n_flags:
        die(f"{n_flags} label check(s) flagged; see {outdir}/label_checks.txt")


# ---------------------------------------------------------------- main

def build(args):
    pool, stats = sentence_pool(args.wordnet_dir, args.shared_dir)
    if stats["shared_texts"] == 0:
        print(f"corpus.py: no shared metadata under {args.shared_dir}: excluding the "
              f"{len(KNOWN_SHARED_OVERLAPS)} known overlaps only", file=sys.stderr)
    plans, used = plan_sets(pool, SETS)
    if args.max_utts:
        plans = {k: v[:args.max_utts] for k, v in plans.items()}
    print(f"corpus.py: {stats}; {used} sentences used", file=sys.stderr)
    wanted = set(args.sets.split(",")) if args.sets else None
    raw_counts = {}
    espeak_counts = {}
    work = tempfile.mkdtemp(prefix="lpvox-corpus-")
    try:
        for st in SETS:
            if (wanted and st["name"] not in wanted) or (st["split"] == "extra" and not wanted):
                continue
            if "needs" in st and not os.path.exists(st["needs"][0]):
                die(f"{st['name']} needs {st['needs'][1]} (apt-get install {st['needs'][1]})")
            rawdir = os.path.join(work, st["name"])
            os.makedirs(rawdir)
            setdir = os.path.join(args.outdir, st["split"], st["name"])
            if os.path.exists(setdir):
                shutil.rmtree(setdir)
            print(f"corpus.py: {st['name']}: {len(plans[st['name']])} utterances",
                  file=sys.stderr)
            if st["engine"] == "flite":
                synth_flite(st, plans[st["name"]], rawdir, args.flite_align)
            elif st["engine"] == "espeak-ng":
                synth_espeak(st, plans[st["name"]], rawdir, espeak_counts)
            else:
                synth_festival(st, plans[st["name"]], rawdir)
            finish_set(st, plans[st["name"]], rawdir, setdir, raw_counts)
            write_license(st, setdir, stats, args.wordnet_dir)
            shutil.rmtree(rawdir)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    run_checks(args.outdir, raw_counts, espeak_counts)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build")
    b.add_argument("outdir")
    b.add_argument("--flite-align", required=True)
    b.add_argument("--shared-dir", default="")
    b.add_argument("--wordnet-dir", default="/usr/share/wordnet")
    b.add_argument("--sets", default="")
    b.add_argument("--max-utts", type=int, default=0, help="first N utterances per set (tests)")
    c = sub.add_parser("check")
    c.add_argument("outdir")
    args = ap.parse_args()
    try:
        if args.cmd == "build":
            build(args)
        else:
            run_checks(args.outdir)
    except (LabelError, OSError, subprocess.CalledProcessError) as e:
        die(str(e))


if __name__ == "__main__":
    main()
