# Evaluation config:
# `uav-marl-eval checkpoint=<run dir>` (its own env; +overrides.<key>=... changes one) or
# `uav-marl-eval policy=relay env=mpe env.n_uavs=4` (stay, random, relay, scout on the env group).
defaults:
  - base_eval_config
  - env: paper
  - planner: cem  # policy=planner and yardstick=true: planner.<key>=...
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
