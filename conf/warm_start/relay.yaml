# Warm start from the scripted RelayPolicy (uav_marl/training/teaching/dagger.py): fit the policy to the
# relay's actions on its own rollouts, then DAgger rounds (roll out the student, the relay
# labels its states, fit on everything so far) with the critic fitted to the student's
# returns (the run's gamma and lambda). Every run with it is a *taught* run, never pure RL.
teacher: relay
teacher_kwargs: {}  # e.g. {spacing: 0.98}: RelayPolicy's chain spacing (a fraction of l_wave)
teacher_frames: 102400
rounds: 8
round_frames: 12800
critic_rounds: 2
steps: 300
minibatch: 2048
lr: 7.0e-4
critic_coeff: 1.0
eval_episodes: 32
# model.slot_head only: the head fitted alone on states of fresh layouts before the clone
slot_steps: 0
slot_batch: 256
slot_lr: 3.0e-3
slot_fit_fresh: 0  # and this many states of fresh layouts in the head's term of every fit step
