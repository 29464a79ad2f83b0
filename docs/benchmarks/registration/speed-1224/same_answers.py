import json,sys
a=json.load(open(sys.argv[1])); b=json.load(open(sys.argv[2]))
pa=a['pairs']; pb=b['pairs']
diff=0
for x,y in zip(pa,pb):
    x=dict(x); y=dict(y)
    for d in (x,y):
        for k in list(d.keys()):
            if 'time' in k or k.endswith('_ms'): d.pop(k)
    if x!=y: diff+=1
print(len(pa), len(pb), "differing pairs (all fields but times):", diff)
