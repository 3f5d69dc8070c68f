# The MPE actuation the paper's code base started from: force 5*u, i.e. a velocity gain
# accel*dt = 0.5 per step. Terminal speed 0.5/(1-0.75) = 2 units/s, 0.2 units per step:
# about 20 units in a 100-step episode, enough to cross the landmark area.
defaults:
  - paper
  - _self_

accel: 5.0
