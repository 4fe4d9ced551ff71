#!/usr/bin/env bash
# Side-by-side CartPole-v1 PPO expert timing: qgail vs Stable-Baselines3 (rl-baselines3-zoo
# settings), same stopping rule (50 deterministic evaluation episodes averaging 500, checked
# every 10 iterations), alternating runs so both see the same machine load.
#   cargo build --release && scripts/bench_expert_cartpole.sh [SEEDS...]
# Needs /tmp/sb3 (see scripts/sb3_ppo_cartpole.py). Prints one line per run.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=("${@:-0 1 2}")
out=$(mktemp -d)
for s in ${seeds[@]}; do
  /usr/bin/time -f "  qgail process: %e s wall, %U+%S s cpu" \
    ./target/release/qgail expert --env CartPole-v1 --algo ppo --episodes 100 --seed "$s" \
    --out "$out/cartpole_$s.npz" --quiet
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(f\"  qgail seed {j['seed']}: reached 500 at {j['reached_target_env_steps']} steps, {j['reached_target_wall_seconds']:.2f} s wall; recorded mean {j['mean_return']:.2f}\")" "$out/cartpole_$s.json"
  /tmp/sb3/bin/python scripts/sb3_ppo_cartpole.py "$s" stop
done
