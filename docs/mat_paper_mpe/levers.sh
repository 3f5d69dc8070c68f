#!/usr/bin/env bash
# The MAT lever study of issue 28: one run per lever and seed, two at a time with one torch
# thread each (what 2 cores hold), each 300 iterations of experiment=paper_mpe (1.92M frames;
# a frame budget, so other work on the machine changes the wall time, not the result).
# Usage: bash docs/mat_paper_mpe/levers.sh RUNS_DIR "name overrides..." ["name overrides..."]
set -euo pipefail
out=$1; shift
train() {
  local name=${1%% *} args=${1#* }
  # shellcheck disable=SC2086
  uav-marl-train experiment=paper_mpe experiment.iterations=300 experiment.eval_every=25 \
    experiment.torch_threads=1 algo.gradient_workers=1 experiment.progress=false \
    experiment.gif=false "hydra.run.dir=$out/$name" $args > "$out/$name.out" 2>&1
}
mkdir -p "$out"
while (($#)); do
  train "$1" & first=$!
  if (($# > 1)); then train "$2" & second=$!; wait "$second"; shift; fi
  wait "$first"; shift
done
# The runs of docs/mat_paper_mpe/study.md (2026-12-18; run through an equivalent two-slot
# queue, the same overrides):
#   base_s0 "experiment.seed=0"; base_s1 "experiment.seed=1"
#   clip0.2_s0 "algo.clip_epsilon=0.2 experiment.seed=0"
#   vclip_off_s0 "algo.clip_value_loss=false experiment.seed=0"
#   lr2e-3_s0 "algo.lr=2e-3 experiment.seed=0"
#   epochs10x1_s0 "algo.epochs=10 algo.minibatches=1 experiment.seed=0"
#   ent0.001_s0 "algo.entropy_coeff=0.001 experiment.seed=0"
#   embd128_s0 "model.n_embd=128 experiment.seed=0" (stopped at 31 iterations: 2.2x the cost)
# Later (2026-12-18, second session, the same queue):
#   vclip_off_s1 "algo.clip_value_loss=false experiment.seed=1"
#   vclip_off_ent0.001_s0 "algo.clip_value_loss=false algo.entropy_coeff=0.001 experiment.seed=0"
#   mappo_matppo_s0 "algo=mappo model.num_cells=128 algo.clip_epsilon=0.05 experiment.seed=0"
#   nonar_s0 "model.autoregressive=false experiment.seed=0"
#   critic_mlp_s0 "model.critic=mlp experiment.seed=0"
#   decentral_s0 "model.encoder_attention=false model.autoregressive=false model.critic=mlp experiment.seed=0"
# Third session (2026-12-18, the same queue):
#   mappo64_matppo_s0 "algo=mappo model.num_cells=64 algo.clip_epsilon=0.05 experiment.seed=0"
#   matmlp128_s0 "model.actor=mlp model.critic=mlp model.actor_cells=128 experiment.seed=0"
#   adameps1e-8_s0 "algo.adam_eps=1e-8 experiment.seed=0"
#   blockgain1_s0 "model.block_gain=1.0 experiment.seed=0" (stopped at 115 iterations: behind
#     the baseline at every evaluation)
#   embd128_s0 "model.n_embd=128 experiment.seed=0" (stopped at 50 iterations: MAPPO 2 x 64
#     learns as 2 x 128 does, so width is not the gap)
#   prenorm_s0 "model.pre_norm=true experiment.seed=0" (stopped at 119 iterations: behind
#     the baseline at every evaluation)
#   clip0.1_s0 "algo.clip_epsilon=0.1 experiment.seed=0"
#   headnorm_off_s0 "model.head_norm=false experiment.seed=0"
#   matmlp128_s1 "model.actor=mlp model.critic=mlp model.actor_cells=128 experiment.seed=1"
#   mappo_matppo_s1 "algo=mappo model.num_cells=128 algo.clip_epsilon=0.05 experiment.seed=1"
#   lr3e-4_s0 "algo.lr=3e-4 experiment.seed=0" (stopped after 200 iterations, the session's end)
#   matmlp128_gelu_s0 "model.actor=mlp model.critic=mlp model.actor_cells=128
#     model.actor_activation=gelu experiment.seed=0"
# Fourth session (2026-12-18, the same queue):
#   blocklr0.1_s0 "algo.block_lr_scale=0.1 experiment.seed=0" (stopped after 200 iterations:
#     level with the baseline at every evaluation)
#   matmlp128_normafter_s0 "model.actor=mlp model.critic=mlp model.actor_cells=128
#     model.actor_norm=after experiment.seed=0"
#   matmlp64_gelu_normafter_s0 "model.actor=mlp model.critic=mlp model.actor_cells=64
#     model.actor_activation=gelu model.actor_norm=after experiment.seed=0"
#   blocklr0.001_s0 "algo.block_lr_scale=0.001 experiment.seed=0"
#   mappo64_depth4_matppo_s0 "algo=mappo model.num_cells=64 model.depth=4
#     algo.clip_epsilon=0.05 experiment.seed=0"
#   blocklr0.001_criticmlp_s0 "algo.block_lr_scale=0.001 model.critic=mlp experiment.seed=0"
#   shallow_criticmlp_s0 "model.block_mlp=false model.head_hidden=false model.critic=mlp
#     experiment.seed=0"
#   shallow_criticmlp_s1 "model.block_mlp=false model.head_hidden=false model.critic=mlp
#     experiment.seed=1"
#   shallow_criticmlp_clip0.2_s0 "model.block_mlp=false model.head_hidden=false
#     model.critic=mlp algo.clip_epsilon=0.2 experiment.seed=0"
#   shallow_s0 "model.block_mlp=false model.head_hidden=false experiment.seed=0" (stopped
#     after 200 iterations: behind the same network beside its own critic at every evaluation)
# model=mat_swarm is the same as "model.block_mlp=false model.head_hidden=false
# model.critic=mlp". Its 60-minute runs (issue 19's protocol; started 2026-12-18, resumed with
# resume=<run dir> experiment.time_budget_s=3600):
#   uav-marl-train experiment=paper_mpe model=mat_swarm experiment.iterations=4000 \
#     experiment.eval_every=10 experiment.torch_threads=1 experiment.seed=0 \
#     experiment.time_budget_s=3600
