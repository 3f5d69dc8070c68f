# Frames per iteration = num_envs * steps_per_env (Table II: 256 x 100).
num_envs: 256
steps_per_env: 100
# true: the training envs start out of phase (env i's first episode at step
# i * max_steps // num_envs), so a rollout shorter than an episode holds all of its phases.
stagger: false
