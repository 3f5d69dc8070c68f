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
from uav_marl.analysis import plotting, sweep_jobs
from uav_marl.config import CONF_DIR, LINK_CONFIGS, Config, EnvConfig, UnitDiscConfig
from uav_marl.envs import UavSwarmEnv
from uav_marl.envs.links import LINK_MODELS, LinkModel

PACKAGE = Path(__file__).parents[1] / "uav_marl"
# UavSwarmEnv's arguments that are not env config keys: the batch, device, seed and the
# action encoding of the gymnasium / PettingZoo views.
NOT_CONFIG = {"self", "num_envs", "device", "seed", "one_hot_actions"}


def test_env_defaults_are_the_envs_own():
    """``EnvConfig`` mirrors ``UavSwarmEnv``'s signature key for key and default for default,
    and ``conf/env/paper.yaml`` (Table II, written out for readers) says the same; the link
    model, a group of its own, is the paper's unit disc by default everywhere."""
    signature = inspect.signature(UavSwarmEnv.__init__).parameters
    env_defaults = {k: p.default for k, p in signature.items() if k not in NOT_CONFIG}
    config_defaults = {f.name: f.default for f in fields(EnvConfig)}
    assert env_defaults.pop("link") is None and config_defaults.pop("link") == "???"
    assert config_defaults == env_defaults
    paper = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "env" / "paper.yaml"))
    assert paper.pop("defaults") == [{"link": "unit_disc"}, "_self_"]
    assert paper == config_defaults
    assert isinstance(Config().env.link, UnitDiscConfig)


def _link_keywords(model) -> dict:
    """A link model's keyword arguments and their defaults, its radio budget's included."""
    keywords = {}
    for cls in reversed(model.__mro__[: model.__mro__.index(LinkModel) + 1]):
        for name, p in inspect.signature(cls.__init__).parameters.items():
            if p.kind is p.KEYWORD_ONLY:
                keywords[name] = p.default
    return keywords


@pytest.mark.parametrize("name", sorted(LINK_MODELS))
def test_link_configs_mirror_the_link_models(name):
    """``conf/env/link/<name>.yaml`` and its schema (``LINK_CONFIGS``) hold the link model's
    keywords and defaults: the radio budget has one home, the model's signature."""
    schema = {f.name: f.default for f in fields(LINK_CONFIGS[name])}
    assert schema.pop("name") == name == LINK_MODELS[name].name
    assert schema == _link_keywords(LINK_MODELS[name])
    yaml = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "env" / "link" / f"{name}.yaml"))
    assert yaml.pop("defaults") == [f"{name}_schema", "_self_"]
    assert yaml == schema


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
    """One list of the keys that do not change what a job learns or plans: Hydra's
    ``exclude_keys`` of the training and the planning apps (job folder names, ``resume=auto``)
    is what the sweep summary and the report ignore."""
    excluded = []
    for name in ("config.yaml", "plan.yaml"):
        cfg = OmegaConf.load(Path(CONF_DIR) / name)
        excluded += [k for k in cfg.hydra.job.config.override_dirname.exclude_keys]
    assert list(sweep_jobs.COSMETIC) == list(dict.fromkeys(excluded))
    kept = sweep_jobs.group_name([f"{key}=1" for key in excluded] + ["env.l_wave=4"])
    assert kept == "env.l_wave=4"
