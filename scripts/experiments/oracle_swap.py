#!/usr/bin/python3
"""What limits a pose network's ATE? Rebuilds its trajectory from its relative poses with parts
replaced by the truth: the sideways step (camera x, y of each pair's translation), the rotation,
or both (the network's translation scaled by the ratio of median step lengths), and scores each
with `bodyslam eval traj --align sim3` as % of the path (docs/cyclevo_training.md, "The flow's
pyramid"). Use it on development sequences, not on evaluation-only data.
  BODYSLAM=build/bodyslam /usr/bin/python3 scripts/experiments/oracle_swap.py GT.txt EST.txt OUT_DIR
"""
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from pose_eval import quat_to_R, read_tum
def R2q(R):
    w=np.sqrt(max(0,1+R[0,0]+R[1,1]+R[2,2]))/2; x=np.sqrt(max(0,1+R[0,0]-R[1,1]-R[2,2]))/2
    y=np.sqrt(max(0,1-R[0,0]+R[1,1]-R[2,2]))/2; z=np.sqrt(max(0,1-R[0,0]-R[1,1]+R[2,2]))/2
    x=np.copysign(x,R[2,1]-R[1,2]); y=np.copysign(y,R[0,2]-R[2,0]); z=np.copysign(z,R[1,0]-R[0,1])
    return np.array([x,y,z,w])
def T(r):
    M=np.eye(4); M[:3,:3]=quat_to_R(r[4:8]); M[:3,3]=r[1:4]; return M
gtp, estp, out = sys.argv[1:4]
gt, est = read_tum(gtp), read_tum(estp); n=min(len(gt),len(est))
G=[T(gt[k]) for k in range(n)]; E=[T(est[k]) for k in range(n)]
rg=[np.linalg.inv(G[k])@G[k+1] for k in range(n-1)]; re=[np.linalg.inv(E[k])@E[k+1] for k in range(n-1)]
s=np.median([np.linalg.norm(a[:3,3]) for a in rg])/np.median([np.linalg.norm(a[:3,3]) for a in re])
def compose(rels, name):
    M=np.eye(4); rows=[]
    for k in range(n):
        q=R2q(M[:3,:3]); rows.append([gt[k,0],*M[:3,3],*q])
        if k<n-1: M=M@rels[k]
    path=os.path.join(out,name+'.txt'); np.savetxt(path,np.array(rows)); return path
variants={}
variants['network']=re
def mix(rot_from, lat_from, fwd_from):
    res=[]
    for k in range(n-1):
        A=np.eye(4); A[:3,:3]=(rg[k] if rot_from=='gt' else re[k])[:3,:3]
        t_net=re[k][:3,3]*s; t_gt=rg[k][:3,3]
        A[:3,3]=[(t_gt if lat_from=='gt' else t_net)[0],(t_gt if lat_from=='gt' else t_net)[1],(t_gt if fwd_from=='gt' else t_net)[2]]
        res.append(A)
    return res
variants['true_sideways']=mix('net','gt','net')
variants['true_rotation']=mix('gt','net','net')
variants['true_rotation_and_sideways']=mix('gt','gt','net')
os.makedirs(out,exist_ok=True)
path_len=sum(np.linalg.norm(G[k+1][:3,3]-G[k][:3,3]) for k in range(n-1))
for name,rels in variants.items():
    p=compose(rels,name)
    o=subprocess.run([os.environ.get('BODYSLAM', 'build/bodyslam'),'eval','traj','--gt',gtp,'--est',p,'--align','sim3'],capture_output=True,text=True).stdout
    ate=[l for l in o.splitlines() if l.startswith('ATE')][0].split()[3]
    print(f"  {name:28s} ATE {100*float(ate)/path_len:.2f} % of path")
