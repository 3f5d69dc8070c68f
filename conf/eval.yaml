# Evaluation config: `uav-marl-eval checkpoint=<run_dir or .pt>`.
defaults:
  - base_eval_config
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
