//! Classical reinforcement learning: PPO, DQN, parallel-worker PPO, expert demonstrations.
