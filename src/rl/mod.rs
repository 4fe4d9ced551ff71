//! Classical reinforcement learning: PPO, DQN, parallel-worker PPO, expert demonstrations.

pub mod a3c_ppo;
pub mod dqn;
pub mod replay;
