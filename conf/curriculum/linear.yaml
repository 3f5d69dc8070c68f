# Landmarks drawn within start * env.limit at first, growing linearly to env.limit over
# `iterations` iterations (uav_marl/training/curriculum.py). Observations keep the scale env.limit.
name: linear
start: 0.3
iterations: 500
