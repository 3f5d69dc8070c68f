# @package _global_
# Warm start from the planner (uav_marl/training/teaching/expert_iteration.py): expert iteration.
# Round 0 plans training layouts (drawn from warm_start.layout_seed's stream, never the
# evaluation seeds) with planner.* (from the relay's sequence) and fits the policy to the
# plans replayed through the env; every later round flies the student greedily on fresh
# training layouts, improves its own episodes with round_iterations of CEM started from them
# (planner.init=policy: never below the student), simplifies the improved plans back
# towards the student wherever that costs no return (planner.simplify_rounds), and fits on
# every plan so far (the critic to the student's sampled returns, as with the relay).
# The planner knows the landmarks and the dynamics: every run with it is *taught by the
# planner*, never pure RL. The plans (layouts and actions) go to <run>/teacher_plans.pt;
# planning seconds count as training time (a plan read from the cache counts the seconds it
# took to make).
warm_start:
  teacher: planner
  teacher_kwargs: {}
  teacher_frames: 6400  # frames of the first plans: 64 layouts of 100 steps
  rounds: 4
  round_frames: 6400  # frames of student episodes per round: the layouts improved per round
  critic_rounds: 1
  steps: 300
  minibatch: 2048
  lr: 7.0e-4
  critic_coeff: 1.0
  eval_episodes: 32
  clone_inputs: student
  layout_seed: null
  round_iterations: 10
  round_confidence: 0.8  # a start that improves at once (docs/planning.md, Cost)
  yardstick: false
planner:  # plans the student can fit: departures that buy no return put back (cem.py)
  simplify_rounds: 3
