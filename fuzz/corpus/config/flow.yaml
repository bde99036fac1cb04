data: {crop: 64, bad_frames: skip}
---SET---
runtime.threads=2
loss.lambda1=-1
