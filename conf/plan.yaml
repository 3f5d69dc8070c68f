# Planning config: `uav-marl-plan` (uav_marl/cli/plan.py), the planner's best sequences under
# an env's reward, evaluated like a policy (eval_metrics.json: coverage, connectivity, landmark
# approach, UAVs away, excess UAVs, the score against hovering and the relay). Reward design
# without training: `uav-marl-plan -m preset=paper_mpe env.w_base=1,2.5,5` plans every weight
# setting and writes <sweep dir>/sweep_summary.md, a row per setting.
defaults:
  - base_eval_config
  - env: paper
  - planner: cem
  - _self_

policy: planner
sampled: false  # a plan is a fixed sequence per episode
gif: false

hydra:
  run:
    dir: outputs/plan/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/plan/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [figures, gif, device]
  callbacks:  # <sweep dir>/sweep_summary.md when a multirun ends
    sweep_summary:
      _target_: uav_marl.analysis.sweep_summary.SweepSummary
