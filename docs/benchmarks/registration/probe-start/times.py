import csv,sys,statistics,os
for d in sys.argv[1:]:
  t=[float(r['time_ms']) for r in csv.DictReader(open(d+'/results.csv')) if r['config']=='adp10']
  t.sort(); q=lambda p:t[int(p*(len(t)-1))]
  print(f"{os.path.basename(d):20s} adp10 time mean {statistics.mean(t):.1f} p50 {q(.5):.1f} p90 {q(.9):.1f} p99 {q(.99):.1f}")
