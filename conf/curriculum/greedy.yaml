# Landmarks drawn within start * env.limit at first; every `every` iterations a greedy
# evaluation at the current range (`episodes` episodes of its own `seed`, never the
# held-out experiment.eval_seed), and the range grows by step * env.limit when its `metric`
# reaches `threshold`, up to env.limit (uav_marl/training/curriculum.py). metric: score
# (against the scripted references at that range) or a report column (coverage_final,
# connected_rate, ...). The evaluation's seconds count as training time.
name: greedy
start: 0.3
threshold: 0.8
step: 0.1
every: 10
episodes: 32
seed: 777
metric: coverage_final
