# Landmarks drawn within start * env.limit at first; the range grows by step * env.limit after
# every iteration whose training episodes reach `threshold` mean coverage, up to env.limit
# (uav_marl/training/curriculum.py). Observations keep the scale env.limit.
name: coverage
start: 0.3
threshold: 0.8
step: 0.1
