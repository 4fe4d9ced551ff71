//! Experience replay memory for DQN (appendix A.1: "an experience replay memory to store the
//! historical trajectories").
//!
//! A fixed-capacity ring buffer of transitions `(s, a, r, s', terminated)`; once full, the
//! oldest transition is overwritten. Minibatches are drawn uniformly *with* replacement from
//! qgail's seeded RNG, so a seed fixes every batch.
//!
//! Only `terminated` is stored as the "done" flag: a transition cut by the time limit
//! (`truncated`) keeps its real next observation and is bootstrapped from it, because the
//! MDP did not end there.

use rand::Rng as _;

use crate::rng::Rng;

/// A ring buffer of transitions with observations stored as `f32`.
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    terminated: Vec<f32>,
    len: usize,
    pos: usize,
}

/// A sampled minibatch, row-major (`obs` and `next_obs` are `[size, obs_dim]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    pub size: usize,
    pub obs_dim: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<u32>,
    pub rewards: Vec<f32>,
    pub next_obs: Vec<f32>,
    /// 1.0 where the episode terminated after this transition, else 0.0.
    pub terminated: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer holding at most `capacity` transitions of `obs_dim`-dimensional
    /// observations. Both must be positive.
    pub fn new(capacity: usize, obs_dim: usize) -> Result<Self, String> {
        if capacity == 0 {
            return Err("replay buffer capacity must be at least 1".into());
        }
        if obs_dim == 0 {
            return Err("replay buffer observation dimension must be at least 1".into());
        }
        Ok(Self {
            capacity,
            obs_dim,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            terminated: vec![0.0; capacity],
            len: 0,
            pos: 0,
        })
    }

    /// Maximum number of transitions kept.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of transitions currently stored.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Store one transition, overwriting the oldest once the buffer is full.
    ///
    /// Panics if an observation does not have `obs_dim` entries (a programming error:
    /// the environment's observation space fixed the dimension).
    pub fn push(
        &mut self,
        obs: &[f64],
        action: usize,
        reward: f64,
        next_obs: &[f64],
        terminated: bool,
    ) {
        assert_eq!(obs.len(), self.obs_dim, "observation length");
        assert_eq!(next_obs.len(), self.obs_dim, "next observation length");
        let row = self.pos * self.obs_dim;
        for (dst, src) in self.obs[row..row + self.obs_dim].iter_mut().zip(obs) {
            *dst = *src as f32;
        }
        for (dst, src) in self.next_obs[row..row + self.obs_dim]
            .iter_mut()
            .zip(next_obs)
        {
            *dst = *src as f32;
        }
        self.actions[self.pos] = action as u32;
        self.rewards[self.pos] = reward as f32;
        self.terminated[self.pos] = if terminated { 1.0 } else { 0.0 };
        self.pos = (self.pos + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draw `batch_size` transitions uniformly with replacement. Panics on an empty buffer.
    pub fn sample(&self, batch_size: usize, rng: &mut Rng) -> Batch {
        assert!(self.len > 0, "sample from an empty replay buffer");
        let d = self.obs_dim;
        let mut b = Batch {
            size: batch_size,
            obs_dim: d,
            obs: Vec::with_capacity(batch_size * d),
            actions: Vec::with_capacity(batch_size),
            rewards: Vec::with_capacity(batch_size),
            next_obs: Vec::with_capacity(batch_size * d),
            terminated: Vec::with_capacity(batch_size),
        };
        for _ in 0..batch_size {
            let i = rng.random_range(0..self.len);
            b.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            b.next_obs
                .extend_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            b.actions.push(self.actions[i]);
            b.rewards.push(self.rewards[i]);
            b.terminated.push(self.terminated[i]);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_buffer_overwrites_oldest() {
        let mut rb = ReplayBuffer::new(3, 1).unwrap();
        assert!(rb.is_empty());
        for k in 0..5 {
            rb.push(&[k as f64], k, k as f64, &[k as f64 + 0.5], k == 4);
        }
        assert_eq!(rb.len(), 3);
        // Slots hold transitions 3, 4, 2 (positions 0, 1, 2).
        let mut seen: Vec<u32> = (0..200)
            .flat_map(|s| rb.sample(4, &mut crate::rng::rng(s)).actions)
            .collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen, vec![2, 3, 4]);
    }

    #[test]
    fn sample_rows_stay_consistent_and_seeded() {
        let mut rb = ReplayBuffer::new(100, 2).unwrap();
        for k in 0..50 {
            let o = [k as f64, -(k as f64)];
            let n = [k as f64 + 1.0, -(k as f64) - 1.0];
            rb.push(&o, k % 3, 0.5 * k as f64, &n, k.is_multiple_of(7));
        }
        let b = rb.sample(32, &mut crate::rng::rng(9));
        assert_eq!(b, rb.sample(32, &mut crate::rng::rng(9)));
        for i in 0..b.size {
            let k = b.obs[2 * i];
            assert_eq!(b.obs[2 * i + 1], -k);
            assert_eq!(b.next_obs[2 * i], k + 1.0);
            assert_eq!(b.actions[i], (k as u32) % 3);
            assert_eq!(b.rewards[i], 0.5 * k);
            assert_eq!(
                b.terminated[i],
                if (k as u32).is_multiple_of(7) {
                    1.0
                } else {
                    0.0
                }
            );
        }
    }

    #[test]
    fn zero_capacity_is_rejected() {
        assert!(ReplayBuffer::new(0, 2).is_err());
        assert!(ReplayBuffer::new(2, 0).is_err());
    }
}
