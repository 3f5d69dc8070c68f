"""What a replay delivered, overall and per landmark, beside the env's graph figures of the same
states: :func:`summarise` (``netsim.json``), :func:`markdown_table` (``netsim.md``) and
:func:`plot_over_episode` (``netsim.png``: PDR and delay over the episode, one line per policy).

Definitions (every figure over the landmarks' data flows; control packets over all nodes):

- ``pdr``: packets delivered at the BS / packets the landmarks' applications sent (a packet
  dropped at its source for want of a route counts as sent and lost);
- ``delay_mean_s``, ``delay_p95_s``: end-to-end delay of the delivered packets (FlowMonitor;
  the 95th percentile at its histogram's 1 ms resolution, the bin's middle);
- ``throughput_bps``: delivered payload (UDP data, no headers) per second of traffic at the
  BS, the episode's sum over landmarks, averaged over episodes (per landmark: that landmark's);
- ``control_packets``: routing packets sent (every transmission, forwarded ones included) per
  episode; ``control_bytes`` likewise;
- ``heard_share``: the env's share of landmark-steps heard (``net/landmark_heard``: the perfect,
  instantaneous router's delivery), ``route_mbps``: its widest-path rate to the BS.
"""

from __future__ import annotations

import math

import numpy as np

from uav_marl.netsim.ns3_replay import DELAY_BIN_S


def _p95(histogram: dict[int, int]) -> float:
    total = sum(histogram.values())
    if total == 0:
        return math.nan
    running = 0
    for b in sorted(histogram):
        running += histogram[b]
        if running >= 0.95 * total:
            return (b + 0.5) * DELAY_BIN_S
    return math.nan  # unreachable


def _merge(histograms) -> dict[int, int]:
    merged: dict[int, int] = {}
    for histogram in histograms:
        for b, count in histogram.items():
            merged[int(b)] = merged.get(int(b), 0) + int(count)
    return merged


def _figures(tx, rx, payload, delay_sum, histogram, control, duration, episodes) -> dict:
    return {
        "pdr": rx / tx if tx else math.nan,
        "delay_mean_s": delay_sum / rx if rx else math.nan,
        "delay_p95_s": _p95(histogram),
        "throughput_bps": 8.0 * payload * rx / (duration * episodes),
        "sent": int(tx),
        "delivered": int(rx),
        **control,
    }


def summarise(results: list[dict], graph: dict, *, meta: dict) -> dict:
    """``netsim.json``'s content from the per-episode results of
    :func:`~uav_marl.netsim.replay.replay_all` and :func:`~uav_marl.netsim.episodes.graph_figures`
    of the same episodes (``heard [E, T, m]``, ``route_bps [E, T, m]``); ``meta`` (policy,
    routing, options, mapping) is stored as it is."""
    episodes = len(results)
    m = len(results[0]["tx"])
    duration = results[0]["duration_s"]
    tx = np.array([r["tx"] for r in results], dtype=float)  # [E, m]
    rx = np.array([r["rx"] for r in results], dtype=float)
    delay = np.array([r["delay_sum_s"] for r in results], dtype=float)
    heard = graph["heard"].float().numpy()  # [E, T, m]
    route = graph["route_bps"].numpy()
    control_packets = np.array([r["control_packets"] for r in results], dtype=float)
    control = {
        "control_packets": float(control_packets.mean()),
        "control_bytes": float(np.mean([r["control_bytes"] for r in results])),
    }
    overall = _figures(
        tx.sum(),
        rx.sum(),
        meta["packet_bytes"],
        delay.sum(),
        _merge(h for r in results for h in r["delay_histogram"]),
        control,
        duration,
        episodes,
    )
    overall["heard_share"] = float(heard.mean())
    overall["route_mbps"] = float(route.mean() / 1e6)
    telemetry_tx = sum(r["telemetry_tx"] for r in results)
    if telemetry_tx:
        overall["telemetry_pdr"] = sum(r["telemetry_rx"] for r in results) / telemetry_tx
    per_landmark = []
    for j in range(m):
        row = _figures(
            tx[:, j].sum(),
            rx[:, j].sum(),
            meta["packet_bytes"],
            delay[:, j].sum(),
            _merge(r["delay_histogram"][j] for r in results),
            {},
            duration,
            episodes,
        )
        row["heard_share"] = float(heard[..., j].mean())
        row["route_mbps"] = float(route[..., j].mean() / 1e6)
        per_landmark.append(row)
    step_tx = np.array([r["step_tx"] for r in results], dtype=float).sum((0, 2))  # [T]
    step_rx = np.array([r["step_rx"] for r in results], dtype=float).sum((0, 2))
    step_delay = np.array([r["step_delay_sum_s"] for r in results], dtype=float).sum((0, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        over_time = {
            "pdr": np.where(step_tx > 0, step_rx / step_tx, np.nan).tolist(),
            "delay_mean_s": np.where(step_rx > 0, step_delay / step_rx, np.nan).tolist(),
            "heard_share": heard.mean((0, 2)).tolist(),
        }
    with np.errstate(invalid="ignore", divide="ignore"):
        per_episode = {
            "pdr": np.where(tx.sum(1) > 0, rx.sum(1) / tx.sum(1), np.nan).tolist(),
            "heard_share": heard.mean((1, 2)).tolist(),
            "control_packets": control_packets.tolist(),
            "wall_s": [r["wall_s"] for r in results],
        }
    return {
        **meta,
        "episodes": episodes,
        **overall,
        "per_landmark": per_landmark,
        "over_time": over_time,
        "per_episode": per_episode,
    }


def format_cell(value, scale=1.0, digits=3) -> str:
    """A table cell: ``value * scale`` at ``digits`` decimals, ``n/a`` for None or NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value * scale:.{digits}f}"


def markdown_table(summaries: dict[str, dict]) -> str:
    """One row per policy-and-protocol (``summaries``: label -> :func:`summarise`'s dict), then
    each landmark's rows: packet figures beside the env's graph figures."""
    head = (
        "| policy | routing | landmark | PDR | env: heard | delay mean (ms) | delay p95 (ms) "
        "| throughput (kbit/s) | env: route (Mbit/s) | control packets / episode |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    rows = []
    for label, s in summaries.items():
        parts = [
            ("all", s, format_cell(s["control_packets"], digits=0)),
            *((str(j), row, "") for j, row in enumerate(s["per_landmark"])),
        ]
        for name, row, control in parts:
            cells = (
                format_cell(row["pdr"]),
                format_cell(row["heard_share"]),
                format_cell(row["delay_mean_s"], 1e3, 1),
                format_cell(row["delay_p95_s"], 1e3, 1),
                format_cell(row["throughput_bps"], 1e-3, 1),
                format_cell(row["route_mbps"], digits=1),
                control,
            )
            rows.append(f"| {label} | {s['routing']} | {name} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows) + "\n"


def plot_over_episode(summaries: dict[str, dict], path) -> None:
    """``path``: PDR (solid; the env's heard share dashed, same colour) and mean delay over the
    episode's steps, one line per label of ``summaries``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (label, s) in enumerate(summaries.items()):
        colour = f"C{i % 10}"
        steps = np.arange(1, len(s["over_time"]["pdr"]) + 1)
        top.plot(steps, s["over_time"]["pdr"], color=colour, label=f"{label}: PDR (ns-3)")
        top.plot(steps, s["over_time"]["heard_share"], color=colour, ls="--", lw=1)
        delay = np.asarray(s["over_time"]["delay_mean_s"], dtype=float) * 1e3
        bottom.plot(steps, delay, color=colour, label=label)
    top.plot([], [], color="grey", ls="--", lw=1, label="env: share heard (the graph's)")
    top.set_ylabel("delivered / sent")
    top.set_ylim(-0.02, 1.02)
    top.legend(fontsize=6.5, loc="upper left", framealpha=0.8)
    bottom.set_ylabel("mean delay (ms)")
    bottom.set_yscale("log")
    bottom.set_xlabel("env step")
    first = next(iter(summaries.values()))
    fig.suptitle(
        f"{first['episodes']} episodes, {first['seconds_per_step']:g} s a step, "
        f"{first['rate_bps'] / 1e3:g} kbit/s per landmark"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
