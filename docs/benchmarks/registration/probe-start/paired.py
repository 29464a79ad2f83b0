import csv,sys,math
def load(d,cfg):
  return {(r['copies'],r['seed']):r['success']=='1' for r in csv.DictReader(open(d+'/results.csv')) if r['config']==cfg}
a,b=sys.argv[1],sys.argv[2]
for cfg in ['registration','adp10']:
  A=load(a,cfg);B=load(b,cfg)
  for c in ['1','2']:
    keys=[k for k in A if k[0]==c]
    gain=sum(1 for k in keys if B[k] and not A[k]); loss=sum(1 for k in keys if A[k] and not B[k])
    n=gain+loss
    # exact two-sided binomial (McNemar)
    p=min(1,2*sum(math.comb(n,i) for i in range(0,min(gain,loss)+1))/2**n) if n else 1
    print(f"{cfg:12s} copies {c}: {sum(A[k] for k in keys)} -> {sum(B[k] for k in keys)}  gained {gain} lost {loss}  p={p:.3f}")
