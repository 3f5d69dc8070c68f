# No warm start: PPO from a fresh network (pure RL).
teacher: null
