# The planner (uav_marl/planning/cem.py, PlannerConfig): the cross-entropy method over
# open-loop sequences of categorical actions [T, n], every candidate of every episode in one
# batched env. A yardstick of what the reward allows (it knows the landmarks and plans each
# episode with its whole state), not a policy to deploy. Read by uav-marl-plan, by
# uav-marl-eval policy=planner and by yardstick=true (score_best).
population: 256  # candidate sequences per episode and iteration
elites: 25  # the best candidates the distribution is refitted to
iterations: 100
smoothing: 0.5  # weight of the old distribution in each refit, in [0, 1)
init: relay  # relay: start from the relay's sequence (never below it); uniform
init_confidence: 0.5  # probability the first distribution puts on the relay's action
elite_memory: false  # true: the last elites compete again with their known returns (no rollout)
patience: 0  # stop planning an episode after this many iterations without a better plan; 0 never
seed: 0
