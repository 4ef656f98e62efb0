"""Session-5 pitch experiments (issue 12; docs/stretch-diagnosis.md section 5)."""
import json, collections, statistics as st, os
c = {}
for l in open("/tmp/stretch/bench-cache.jsonl"):
    e = json.loads(l); c[e["key"]] = e["result"]
files = [json.loads(l)["file"] for l in open("/tmp/pitch2/x_base.jsonl")]
def spk(b):
    for s in ["aew","axb","p225","p226","p227","p228"]:
        if os.path.basename(b).startswith(s): return s
    return "mfa_author"
vals = collections.defaultdict(dict)
for k, r in c.items():
    m, row, f = k.split("|")[:3]
    if row == "pitch1.2" and f in files:
        vals[m][f] = r["pesq"]
print({m: len(v) for m, v in vals.items()})
for m in vals: print(m, "%.3f" % st.median(vals[m].values()))
best = {}
for s in sorted({spk(f) for f in files}):
    b = max((st.median([vals[m][f] for f in files if spk(f)==s]), m) for m in ["sox","soundstretch","rb_r2","rb_r3"])
    best[s] = b
    print(s, "%.2f %s" % b)
json.dump({s: b[0] for s, b in best.items()}, open("/tmp/pitch2/best.json", "w"))
