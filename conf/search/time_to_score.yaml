# @package _global_
# Update-schedule search for time-to-score with Hydra's Optuna sweeper (TPE), on any
# experiment (quick by default), pure RL unless a teacher is asked for:
#
#   uav-marl-train -m search=time_to_score [hydra.sweeper.n_trials=12] [hydra/launcher=joblib]
#
# Each trial returns the training seconds (warm start included) until its greedy score first
# reached 1.0, from greedy evaluations every experiment.eval_every iterations
# (uav_marl/analysis/time_to_score.py); a trial that never got there counts twice its budget. Lower is
# better. Results: <sweep dir>/optimization_results.yaml and sweep_summary.md.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

experiment:
  objective: seconds_to_score_1.0
  eval_every: 5
  stop_at_score: 1.0  # a trial ends once it is there: nothing spent past the level it measures
  gif: false

hydra:
  sweeper:
    direction: minimize
    study_name: time_to_score
    n_trials: 12
    n_jobs: 1
    sampler:
      seed: 0
    params:
      algo.epochs: range(2, 10)
      algo.minibatches: choice(1, 2, 4, 8)
      collector.num_envs: choice(32, 64, 128)
      algo.lr: tag(log, interval(1e-4, 3e-3))
