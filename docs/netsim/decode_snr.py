"""The SNR each 802.11g OFDM rate needs in ns-3 (YANS, its default error model) to deliver
half of a landmark's 512-byte UDP packets over one hop, found by bisection on the distance
under the env's sinr budget without interference: the numbers behind
uav_marl.netsim.scenario.DECODE_SNR_DB. ``python docs/netsim/decode_snr.py``."""

import dataclasses

import torch

from uav_marl.envs.links import make_link
from uav_marl.netsim.ns3_replay import simulate
from uav_marl.netsim.options import WIFI_RATES_MBPS, NetsimOptions
from uav_marl.netsim.scenario import scenario_of


def pdr(link, distance, rate):
    uav = torch.tensor([[distance, 0.0]]).expand(11, 1, 2).clone()
    options = NetsimOptions(settle_s=4.0, routing="olsr", wifi_rate_mbps=rate)
    scenario = scenario_of(uav, torch.tensor([[distance, 0.3]]), link, options)
    # the sensitivity far below: the decoding alone limits the range (scenario_of refuses a
    # threshold below DECODE_SNR_DB, the figures this script measures)
    channel = dataclasses.replace(scenario.channel, rx_sensitivity_dbm=link.noise_dbm - 10.0)
    result = simulate(dataclasses.replace(scenario, channel=channel), options)
    return result["rx"][0] / result["tx"][0]


def main():
    link = make_link(50.0, {"name": "sinr", "activity": 0.0, "threshold_db": 20.0})
    for rate in WIFI_RATES_MBPS:
        near, far = 0.1, 25.0
        for _ in range(14):
            mid = (near + far) / 2
            near, far = (mid, far) if pdr(link, mid, rate) >= 0.5 else (near, mid)
        print(f"{rate:2d} Mbit/s: {link.snr_db_at(near):5.2f} dB (one hop of {near * 100:.0f} m)")


if __name__ == "__main__":
    main()
