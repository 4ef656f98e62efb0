"""Session-5 pitch experiments (issue 12; docs/stretch-diagnosis.md section 5)."""
import json, os, sys, statistics as st, collections
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
rows = [json.loads(l) for l in open(sys.argv[1])]
def spk(f):
    import os
    b = os.path.basename(f)
    for s in ["aew","axb","p225","p226","p227","p228"]:
        if b.startswith(s): return s
    return "mfa_author"
by = collections.defaultdict(list)
for r in rows: by[spk(r["file"])].append(r)
med = lambda k, rr: st.median([r[k] for r in rr if r.get(k) is not None])
print("%-40s pesq %.3f warp %.3f f0 %.3f f0_2 %.2f stoi %.3f | %s | warpmax %.3f" % (sys.argv[2][:40], med("pesq", rows), med("warp", rows), med("f0", rows), med("f0_2pct", rows), med("stoi", rows),
   " ".join("%s %.2f" % (s, med("pesq", by[s])) for s in sorted(by)), max(med("warp", by[s]) for s in by)))
