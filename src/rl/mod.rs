//! Classical reinforcement learning: PPO, DQN, parallel-worker PPO, expert demonstrations.

pub mod dqn;
pub mod replay;
