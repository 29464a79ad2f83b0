# Every non-time field of two adpro-bench-inc --repeats runs, row by row (keyed by seed, repeat, copies):
#   /usr/bin/python3 same_rows.py A.json B.json
import json,sys
a=json.load(open(sys.argv[1]))['rows']; b=json.load(open(sys.argv[2]))['rows']
k=lambda r:(r['seed'],r['repeat'],r['copies'])
da={k(r):r for r in a}; assert len(da)==len(a)
diff=[x for x in b if any(da[k(x)][f]!=x[f] for f in x if not f.endswith('_ms'))]
print(len(diff),'of',len(b),'rows differ (every field but the times)')
