"""The study's tables and figures from its replays: ``python docs/netsim/study_table.py OUT
[--out docs/netsim]``, OUT as docs/netsim/study.sh wrote it (``OUT/<preset>/<policy>/<routing>/
netsim.json``). Writes ``study.md`` (one row per preset, policy and protocol: the packet figures
beside the env's graph figures and the env's coverage and connectivity), ``study.json`` (the
same figures) and ``study_<preset>_<routing>.png`` (PDR and delay over the episode, one line
per policy)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from uav_marl.netsim.summary import format_cell as cell
from uav_marl.netsim.summary import plot_over_episode

ROUTING = ("aodv", "olsr", "dsdv")
KEYS = (
    "policy",
    "routing",
    "episodes",
    "pdr",
    "heard_share",
    "delay_mean_s",
    "delay_p95_s",
    "throughput_bps",
    "route_mbps",
    "control_packets",
    "coverage_final",
    "connected_rate",
)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("root", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/netsim"))
    args = parser.parse_args()
    rows, figures = [], {}
    for path in sorted(args.root.glob("*/*/*/netsim.json")):
        routing, name, preset = path.parent.name, path.parent.parent.name, path.parents[2].name
        summary = json.loads(path.read_text())
        rows.append({"preset": preset, "name": name, **{k: summary.get(k) for k in KEYS}})
        figures.setdefault((preset, routing), {})[summary["policy"]] = summary
    order = {r: i for i, r in enumerate(ROUTING)}
    rows.sort(key=lambda r: (r["preset"], order[r["routing"]], -(r["pdr"] or 0)))
    lines = [
        "| preset | routing | policy | PDR | env: heard | PDR / heard | delay mean (ms) "
        "| delay p95 (ms) | throughput (kbit/s) | env: route (Mbit/s) | control packets / episode "
        "| env: coverage | env: connected |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio = r["pdr"] / r["heard_share"] if r["heard_share"] else math.nan
        lines.append(
            f"| {r['preset']} | {r['routing']} | {r['policy']} | {cell(r['pdr'])} "
            f"| {cell(r['heard_share'])} | {cell(ratio, digits=2)} "
            f"| {cell(r['delay_mean_s'], 1e3, 1)} | {cell(r['delay_p95_s'], 1e3, 1)} "
            f"| {cell(r['throughput_bps'], 1e-3, 1)} | {cell(r['route_mbps'], digits=1)} "
            f"| {cell(r['control_packets'], digits=0)} | {cell(r['coverage_final'])} "
            f"| {cell(r['connected_rate'])} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "study.md").write_text("\n".join(lines) + "\n")
    (args.out / "study.json").write_text(json.dumps(rows, indent=1))
    for (preset, routing), summaries in figures.items():
        plot_over_episode(summaries, args.out / f"study_{preset}_{routing}.png")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
