"""Each concept has one home: the values written in more than one place for readers (the env's
defaults, an algorithm's YAML) are checked against that home, and the names used everywhere
(the figures, the scripted references, the keys that do not change what a job learns) are
defined once."""

import inspect
import re
from dataclasses import MISSING, fields
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from uav_marl.algorithms import ALGORITHMS, AlgorithmConfig
from uav_marl.analysis import plotting, sweep_summary
from uav_marl.config import CONF_DIR, EnvConfig
from uav_marl.envs import UavSwarmEnv

PACKAGE = Path(__file__).parents[1] / "uav_marl"
# UavSwarmEnv's arguments that are not env config keys: the batch, device, seed and the
# action encoding of the gymnasium / PettingZoo views.
NOT_CONFIG = {"self", "num_envs", "device", "seed", "one_hot_actions"}


def test_env_defaults_are_the_envs_own():
    """``EnvConfig`` mirrors ``UavSwarmEnv``'s signature key for key and default for default,
    and ``conf/env/paper.yaml`` (Table II, written out for readers) says the same."""
    signature = inspect.signature(UavSwarmEnv.__init__).parameters
    env_defaults = {k: p.default for k, p in signature.items() if k not in NOT_CONFIG}
    config_defaults = {f.name: f.default for f in fields(EnvConfig)}
    assert config_defaults == env_defaults
    paper = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "env" / "paper.yaml"))
    assert paper == config_defaults


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_an_algorithms_yaml_holds_only_its_own_keys(name):
    """The update schedule every algorithm shares lives in ``AlgorithmConfig`` alone: an
    algorithm's YAML sets only the keys its own dataclass (or the algorithm it extends)
    declares, to its defaults."""
    schema = ALGORITHMS[name]
    below_base = schema.__mro__[: schema.__mro__.index(AlgorithmConfig)]
    declared = {key for cls in below_base for key in cls.__dict__.get("__annotations__", {})}
    own = {
        f.name: f.default if f.default is not MISSING else f.default_factory()
        for f in fields(schema)
        if f.name in declared
    }
    yaml = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "algo" / f"{name}.yaml"))
    yaml.pop("defaults")
    shared = set(yaml) & ({f.name for f in fields(AlgorithmConfig)} - set(own))
    assert not shared, f"conf/algo/{name}.yaml restates the shared schedule: {sorted(shared)}"
    assert yaml == {k: own[k] for k in yaml}


def test_figure_names_and_references_are_named_once():
    """Figure file names appear in ``analysis/plotting.py`` only; the scripted references'
    tuple in ``envs/heuristics.py`` only."""
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        if path.name != "plotting.py":
            names = [n for n in plotting.FIGURES.values() if n in text]
            assert not names, f"{path} names the figures {names}: use plotting.FIGURES"
        if path.name != "heuristics.py":
            assert not re.search(r"\(\s*\"stay\",\s*\"relay\"\s*\)", text), path


def test_the_sweep_summary_ignores_what_hydra_leaves_out_of_job_names():
    """One list of the keys that do not change what a job learns: Hydra's ``exclude_keys``
    (job folder names, ``resume=auto``) is what the sweep summary and the report ignore."""
    cfg = OmegaConf.load(Path(CONF_DIR) / "config.yaml")
    excluded = list(cfg.hydra.job.config.override_dirname.exclude_keys)
    assert list(sweep_summary.COSMETIC) == excluded
    kept = sweep_summary.group_name([f"{key}=1" for key in excluded] + ["env.l_wave=4"])
    assert kept == "env.l_wave=4"
