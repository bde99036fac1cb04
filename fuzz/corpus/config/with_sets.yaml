loss:
  lambda2: 1.5
train:
  steps: 10
---SET---
data.train=[a,b]
train.lr=1e-3
model.encoder_widths=[4,8,16]
