# Where a map misses the true surface: the fraction of SEQ/mesh.ply vertices farther than 1 mm
# from OUT/mesh.ply (placed by the first ground-truth pose), by distance to the nearest camera and
# by the nearest frame. /usr/bin/python3 scripts/map_gaps.py SEQ OUT (Debian python3-open3d).
# Used on colon_eval (docs/slam_results.md); Open3D 0.16 asserts on the synth meshes.
import numpy as np, open3d as o3d, sys
seq, run = sys.argv[1], sys.argv[2]
def load(p):
    rows=[l.split() for l in open(p) if l.strip() and not l.startswith('#')]
    out=[]
    for r in rows:
        v=list(map(float,r[1:8])); x,y,z,w=v[3:7]
        R=np.array([[1-2*(y*y+z*z),2*(x*y-z*w),2*(x*z+y*w)],[2*(x*y+z*w),1-2*(x*x+z*z),2*(y*z-x*w)],[2*(x*z-y*w),2*(y*z+x*w),1-2*(x*x+y*y)]])
        T=np.eye(4); T[:3,:3]=R; T[:3,3]=v[:3]; out.append(T)
    return out
gt=load(seq+'/groundtruth.txt')
est=o3d.io.read_triangle_mesh(run+'/mesh.ply'); est.transform(gt[0])
truth=o3d.io.read_triangle_mesh(seq+'/mesh.ply')
scene=o3d.t.geometry.RaycastingScene(); scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(est))
P=np.asarray(truth.vertices).astype(np.float32)
d=scene.compute_distance(o3d.core.Tensor(P)).numpy()
miss=d>1e-3
C=np.array([T[:3,3] for T in gt])
# nearest camera distance, and depth in the nearest camera along its axis
dc=np.min(np.linalg.norm(P[:,None,:]-C[None,::5,:],axis=2),axis=1)
print("missing %.1f %% of %d"%(100*miss.mean(), len(P)))
for lo,hi in [(0,0.02),(0.02,0.05),(0.05,0.1),(0.1,0.2),(0.2,0.3),(0.3,1)]:
    sel=(dc>=lo)&(dc<hi)
    if sel.any(): print("nearest camera %.2f-%.2f m: %d vertices, %.1f %% missing"%(lo,hi,sel.sum(),100*miss[sel].mean()))
# along the path: project onto the trajectory index
idx=np.argmin(np.linalg.norm(P[:,None,:]-C[None,::5,:],axis=2),axis=1)*5
for a in range(0,300,50):
    sel=(idx>=a)&(idx<a+50)
    if sel.any(): print("nearest frame %d-%d: %d vertices, %.1f %% missing"%(a,a+49,sel.sum(),100*miss[sel].mean()))
