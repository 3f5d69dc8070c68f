#!/usr/bin/env bash
# The packet-level study of docs/netsim.md: every policy's 64 held-out episodes (evaluation
# seed 12345) flown once per preset and replayed under AODV (<name>/aodv, its episodes.npz),
# then replayed under OLSR and DSDV from that file (one Hydra multirun: both in one process,
# ns-3 imported once).
# Resumable: a replay whose netsim.json exists is skipped. Then study_table.py gathers them.
#   bash docs/netsim/study.sh [OUT]   (OUT: runs/netsim_study)
set -euo pipefail
OUT=${1:-runs/netsim_study}
EPISODES=${EPISODES:-64}
mkdir -p "$OUT"

# name | preset | what flies (policy=... or checkpoint=...) | extra keys
FLIGHTS=(
  "mission/hovering|mission|policy=stay preset=mission|"
  "mission/relay|mission|policy=relay preset=mission|"
  "mission/planner|mission|policy=planner preset=mission|"
  "mission/mat_taught|mission|checkpoint=pretrained/mission|"
  "mission/mat_slots|mission|checkpoint=pretrained/mission_slots|"
  "mission/mat_pure_rl|mission|checkpoint=pretrained/paper_mpe|"
  "mission_sinr/hovering|mission_sinr|policy=stay preset=mission_sinr|"
  "mission_sinr/relay|mission_sinr|policy=relay preset=mission_sinr|"
  "mission_sinr/mat_taught|mission_sinr|checkpoint=pretrained/mission|+overrides.link={name:sinr,activity:0.5}"
  "mission_sinr/planner|mission_sinr|policy=planner preset=mission_sinr|"
  "mission_sinr/mat_slots|mission_sinr|checkpoint=pretrained/mission_slots|+overrides.link={name:sinr,activity:0.5}"
  "mission_sinr/mat_pure_rl|mission_sinr|checkpoint=pretrained/paper_mpe|+overrides.link={name:sinr,activity:0.5}"
)

for flight in "${FLIGHTS[@]}"; do
  IFS='|' read -r name preset what extra <<<"$flight"
  dir="$OUT/$name"
  if [[ ! -f "$dir/aodv/netsim.json" ]]; then
    # shellcheck disable=SC2086
    uav-marl-netsim $what $extra episodes="$EPISODES" routing=aodv workers=1 \
      experiment.torch_threads=1 hydra.run.dir="$dir/aodv"
  fi
  todo=()
  for routing in olsr dsdv; do
    [[ -f "$dir/$routing/netsim.json" ]] || todo+=("$routing")
  done
  if ((${#todo[@]})); then
    list=$(IFS=,; echo "${todo[*]}")
    uav-marl-netsim -m episodes_file="$dir/aodv/episodes.npz" routing="$list" workers=1 \
      hydra.sweep.dir="$dir" hydra.sweep.subdir='${routing}'
  fi
done
python docs/netsim/study_table.py "$OUT" --out docs/netsim
