#!/bin/bash
# The radio comparison of docs/radio.md: the scripted relay and a MAT policy trained on
# `quick` under the unit disc, evaluated on 64 held-out episodes (seed 12345) under the unit
# disc and under `sinr` (CSMA at activity 0.1 and 0.5, ALOHA at 0.1), plus the relay on the
# paper's swarm (MPE actuation). Run from the repository root:
#   bash docs/radio/compare.sh <checkpoint of a quick run> [out dir, default docs/radio/evals]
# Then: python docs/radio/table.py docs/radio/evals
set -euo pipefail
checkpoint=$1
out=${2:-docs/radio/evals}
export OMP_NUM_THREADS=1
quick="env=mpe env.n_uavs=3 env.n_landmarks=1 env.limit=6.0 env.visit_radius=1.0 env.shared_reward=true"
declare -A links=(
  [unit_disc]=""
  [sinr_csma_0.1]="name:sinr,activity:0.1"
  [sinr_csma_0.5]="name:sinr,activity:0.5"
  [sinr_aloha_0.1]="name:sinr,activity:0.1,carrier_sense:0.0"
)
for label in unit_disc sinr_csma_0.1 sinr_csma_0.5 sinr_aloha_0.1; do
  spec=${links[$label]}
  if [ -z "$spec" ]; then
    env_link=(); overrides=()
  else
    keys=${spec#name:sinr}; keys=${keys#,}
    env_link=(env/link=sinr)
    [ -n "$keys" ] && for kv in ${keys//,/ }; do env_link+=("env.link.${kv%%:*}=${kv#*:}"); done
    overrides=("+overrides.link={$spec}")
  fi
  uav-marl-eval policy=relay $quick "${env_link[@]}" episodes=64 gif=false \
    hydra.run.dir="$out/quick_relay/$label" > /dev/null
  uav-marl-eval checkpoint="$checkpoint" "${overrides[@]}" episodes=64 gif=false \
    hydra.run.dir="$out/quick_mat/$label" > /dev/null
  uav-marl-eval policy=relay env=mpe "${env_link[@]}" episodes=64 gif=false \
    hydra.run.dir="$out/paper_mpe_relay/$label" > /dev/null
  echo "done $label"
done
