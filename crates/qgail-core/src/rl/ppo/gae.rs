//! Generalised advantage estimation (eq 16) and discounted returns (the target of eq 17).
//!
//! With δ_t = e_t + γ V(s_{t+1}) − V(s_t), the truncated GAE of eq 16 is
//! Â_t = Σ_k (λγ)^k δ_{t+k} (the paper writes the trace-decay λ as ξ), computed backwards
//! as Â_t = δ_t + γλ (1 − d_t) Â_{t+1}, where d_t marks the end of an episode at step t.
//! The value target is R_t = Â_t + V(s_t) (the λ-return; λ = 1 gives eq 17's discounted
//! sum of rewards).
//!
//! `next_values[t]` is V(s_{t+1}) as the caller decides it ([`super::Batch::from_rollout`]):
//! 0 after a terminal state (or the absorbing state's value, with absorbing states), the value
//! of the final observation after a time-limit truncation, the next state's value otherwise.
//! This keeps terminated and truncated episodes apart (Pardo et al. 2018).
//!
//! Arrays are time-major: element `t * num_envs + i` is step `t` of environment copy `i`.

/// Advantages and returns from rewards, values and episode ends; see the module docs.
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    next_values: &[f32],
    dones: &[bool],
    num_envs: usize,
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    assert!(
        values.len() == n
            && next_values.len() == n
            && dones.len() == n
            && num_envs > 0
            && n.is_multiple_of(num_envs),
        "gae: arrays must have equal length, a multiple of num_envs"
    );
    let steps = n / num_envs;
    let mut adv = vec![0f32; n];
    for i in 0..num_envs {
        let mut running = 0f64;
        for t in (0..steps).rev() {
            let k = t * num_envs + i;
            let delta = rewards[k] as f64 + gamma * next_values[k] as f64 - values[k] as f64;
            let carry = if dones[k] {
                0.0
            } else {
                gamma * lambda * running
            };
            running = delta + carry;
            adv[k] = running as f32;
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computed_example() {
        // One copy, 3 steps, episode ends (terminated) after step 1, bootstrap at the end.
        // γ = 0.9, λ = 0.5, rewards 1, 2, 3; V = 0.5, 1.0, 2.0; V(s_3) = 4.
        // δ_2 = 3 + 0.9·4 − 2 = 4.6                 → Â_2 = 4.6
        // δ_1 = 2 + 0 − 1 = 1 (terminal)            → Â_1 = 1      (no carry past the end)
        // δ_0 = 1 + 0.9·1 − 0.5 = 1.4              → Â_0 = 1.4 + 0.45·1 = 1.85
        let (adv, ret) = gae(
            &[1.0, 2.0, 3.0],
            &[0.5, 1.0, 2.0],
            &[1.0, 0.0, 4.0],
            &[false, true, false],
            1,
            0.9,
            0.5,
        );
        let want = [1.85f32, 1.0, 4.6];
        for (a, w) in adv.iter().zip(want) {
            assert!((a - w).abs() < 1e-6, "{adv:?}");
        }
        assert!((ret[0] - 2.35).abs() < 1e-6 && (ret[2] - 6.6).abs() < 1e-6);
    }

    #[test]
    fn lambda_one_gives_discounted_returns_of_eq17() {
        // V ≡ 0, λ = 1, terminal at the end: R_t = Σ γ^k r_{t+k}.
        let (_, ret) = gae(
            &[1.0, 1.0, 1.0],
            &[0.0; 3],
            &[0.0; 3],
            &[false, false, true],
            1,
            0.5,
            1.0,
        );
        assert_eq!(ret, vec![1.75, 1.5, 1.0]);
    }

    #[test]
    fn copies_are_independent_in_time_major_layout() {
        // Two copies interleaved: copy 1 has zero rewards.
        let (adv, _) = gae(
            &[1.0, 0.0, 1.0, 0.0],
            &[0.0; 4],
            &[0.0; 4],
            &[false, false, true, true],
            2,
            1.0,
            1.0,
        );
        assert_eq!(adv, vec![2.0, 0.0, 1.0, 0.0]);
    }
}
