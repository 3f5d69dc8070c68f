# @package _global_
# Reward-weight search with Hydra's Optuna sweeper (TPE), on any experiment (quick by default):
#
#   uav-marl-train -m search=reward_weights [hydra.sweeper.n_trials=12] [hydra/launcher=joblib]
#
# Each trial trains with its own w_connectivity, w_base and w_separation (w_landmark = 1 sets
# the scale) and returns its final greedy evaluation scored with Table II's weights
# (experiment.objective = table2/score: 0 hovering at the BS, 1 the scripted relay), so no
# trial can win by making its own penalties small. The ranges hold Table II's values (quick's
# 3 UAVs: w_c = limit (n + 1) / 2 = 12, w_b = L_wave = 5, w_u = 1; the paper's 6: w_c = 45.5).
# Results: <sweep dir>/optimization_results.yaml (the best weights and objective) and
# sweep_summary.md (every trial).
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment:
  objective: table2/score
  gif: false

hydra:
  sweeper:
    direction: maximize
    study_name: reward_weights
    n_trials: 12
    n_jobs: 1  # trials asked for at once; with hydra/launcher=joblib they run in parallel
    sampler:
      seed: 0
    params:
      env.w_connectivity: interval(1.0, 60.0)
      env.w_base: interval(0.5, 10.0)
      env.w_separation: interval(0.0, 2.0)
