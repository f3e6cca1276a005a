#!/usr/bin/env python3
"""The default scenario's maintenance figures quoted in the README (issue 13), from a finished
run's inspections.parquet and events.parquet: per policy the tampings, the share of
section-inspections within the tamping limit, the share of tamped sections above it at the next
inspection, the re-tamping intervals (P10/P50/P90 of those the horizon lets finish) and their
Kaplan-Meier survival with the horizon as censoring.

Usage: scripts/maintenance-figures.py RUN_DIR [HORIZON_YEARS=10] [LIMIT_MM=1.5]  (needs pyarrow)
"""
import statistics, sys

import pyarrow.parquet as pq
d=sys.argv[1]; H=float(sys.argv[2]) if len(sys.argv)>2 else 10.0; LIMIT=float(sys.argv[3]) if len(sys.argv)>3 else 1.5
ins=pq.read_table(f'{d}/inspections.parquet').to_pylist()
ev=pq.read_table(f'{d}/events.parquet').to_pylist()
for pol in ['today','worn-freight-bogies']:
    I=[r for r in ins if r['policy']==pol]
    within=statistics.fmean([r['sd_d1_mm']<=LIMIT for r in I])
    E=sorted([e for e in ev if e['policy']==pol and e['kind'] in ('tamping','urgent-tamping')],key=lambda e:(e['realisation'],e['section'],e['years']))
    urgent=sum(1 for e in ev if e['policy']==pol and e['kind'] not in ('tamping',))
    above=[];fin=[];cens=[]
    for e in E:
        nxt=[r for r in I if r['realisation']==e['realisation'] and r['section']==e['section'] and r['years']>e['years']+1e-6]
        if nxt: above.append(min(nxt,key=lambda r:r['years'])['sd_d1_mm']>LIMIT)
        later=[f for f in E if f['realisation']==e['realisation'] and f['section']==e['section'] and f['years']>e['years']+1e-6]
        if later: fin.append(min(f['years'] for f in later)-e['years'])
        else: cens.append(H-e['years'])
    # Kaplan-Meier
    times=sorted(set(fin)); S=1.0; surv=[]
    obs=[(t,1) for t in fin]+[(t,0) for t in cens]
    for t in times:
        n=sum(1 for x,_ in obs if x>=t-1e-9); dd=sum(1 for x,k in obs if k and abs(x-t)<1e-9)
        S*=1-dd/n; surv.append((t,S))
    def S_at(x):
        s=1.0
        for t,v in surv:
            if t<=x+1e-9: s=v
        return s
    med=next((t for t,v in surv if v<=0.5),None)
    q=statistics.quantiles(fin,n=10,method='inclusive') if len(fin)>1 else []
    p=[round(q[0],2),round(q[4],2),round(q[8],2)] if q else []
    print(pol, f"tampings {len(E)} within {within*100:.1f}% above-next {(f'{statistics.fmean(above)*100:.0f}%' if above else 'n/a')} (n={len(above)}) finished {len(fin)} P10/50/90 {p} censored {len(cens)} KM 1y {S_at(1.0)*100:.0f}% 2y {S_at(2.0)*100:.0f}% median {med} other-events {urgent} inspections {len(I)}")
