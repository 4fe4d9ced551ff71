"""Regenerates crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole*.npz: 3 random-policy CartPole-v1 episodes
written with plain numpy from Gymnasium rollouts (float32 observations, int64 actions, `<U`
strings), compressed and uncompressed, exactly as docs/expert-npz.md shows.

    /tmp/sb3/bin/python scripts/make_npz_fixture.py   # any venv with gymnasium and numpy
"""
import gymnasium as gym, numpy as np

env = gym.make("CartPole-v1")
env.action_space.seed(0)
policy = lambda obs: env.action_space.sample()
O, A, R, E = [], [], [], []
for ep in range(3):
    (obs, _), done = env.reset(seed=ep), False
    while not done: a = policy(obs); O.append(obs); A.append(a); E.append(ep); obs, r, term, trunc, _ = env.step(a); R.append(r); done = term or trunc
arrays = dict(observations=np.array(O), actions=np.array(A), rewards=np.array(R), episode_lengths=np.bincount(E))
np.savez_compressed("crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole.npz", **arrays, env_id="CartPole-v1", algo="random", seed=0)
np.savez("crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole_uncompressed.npz", **arrays, env_id="CartPole-v1")
print("episode_lengths", arrays["episode_lengths"].tolist(), "first obs", arrays["observations"][0].tolist(), "actions[:5]", arrays["actions"][:5].tolist())
