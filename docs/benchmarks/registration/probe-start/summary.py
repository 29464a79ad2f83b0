import csv,collections,sys,statistics,glob,os
# per run: successes of registration / adp10 by copies, median time per action of adp10 by copies
print("| run | registration c1 | c2 | ADP-10 c1 | c2 | ADP-10 of 800 | ADP-10 median ms c1 / c2 | p90 ms c1 |")
print("|---|---|---|---|---|---|---|---|")
for d in sys.argv[1:]:
  if not os.path.exists(d+'/results.csv'): continue
  s=collections.Counter(); t=collections.defaultdict(list)
  for r in csv.DictReader(open(d+'/results.csv')):
    k=(r['config'],r['copies']); s[k]+=r['success']=='1'; t[k].append(float(r['time_ms']))
  q=lambda v,p: sorted(v)[int(p*(len(v)-1))]
  print(f"| {os.path.basename(d)} | {s['registration','1']} | {s['registration','2']} | {s['adp10','1']} | {s['adp10','2']} | {s['adp10','1']+s['adp10','2']} | {statistics.median(t['adp10','1']):.1f} / {statistics.median(t['adp10','2']):.1f} | {q(t['adp10','1'],0.9):.1f} |")
