"""The shared speech set's layout, for the scripts that read it (../shared/data/speech, or
LPVOX_SPEECH_DIR): folders with metadata.tsv, wav/<utt>.wav and align/<utt>.tsv."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.environ.get('LPVOX_SPEECH_DIR', os.path.join(ROOT, '..', 'shared', 'data', 'speech'))


def utterances(root=SHARED):
    """Every utterance of the labelled folders under `root` (the shared set by default), in
    folder then metadata order: its metadata row as a dict (utt, speaker, sex, …) plus 'wav'
    and 'align', the paths of its audio and phone labels."""
    out = []
    for sub in sorted(os.listdir(root)):
        meta = os.path.join(root, sub, 'metadata.tsv')
        if not os.path.isfile(meta):
            continue
        with open(meta) as f:
            header = f.readline().rstrip('\n').split('\t')
            for line in f:
                if not line.strip():
                    continue
                row = dict(zip(header, line.rstrip('\n').split('\t')))
                row['wav'] = os.path.join(root, sub, 'wav', row['utt'] + '.wav')
                row['align'] = os.path.join(root, sub, 'align', row['utt'] + '.tsv')
                out.append(row)
    return out


def phones(align_path):
    """An utterance's phone labels (align/<utt>.tsv: a header, then start_s, end_s, phone) as
    [(start, end, phone)] in seconds."""
    with open(align_path) as f:
        f.readline()
        rows = (line.rstrip('\n').split('\t') for line in f if line.strip())
        return [(float(a), float(b), p) for a, b, p, *_ in rows]


def speakers():
    """speaker -> [utterance rows] (see utterances)."""
    out = {}
    for row in utterances():
        out.setdefault(row['speaker'], []).append(row)
    return out
