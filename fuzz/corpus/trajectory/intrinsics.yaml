width: 64
height: 48
fx: 40
fy: 40
cx: 31.5
cy: 23.5
depth_unit_m: 0.0001
distortion: [0.1, 0, 0, 0, 0]
fps: 30
num_frames: 12
extra: 1
