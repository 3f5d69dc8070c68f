# Frames per iteration = num_envs * steps_per_env (Table II: 256 x 100).
num_envs: 256
steps_per_env: 100
