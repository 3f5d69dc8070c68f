"""The jobs of a Hydra multirun and the overrides that tell them apart: what the sweep
summary (:mod:`uav_marl.analysis.sweep_summary`), its heatmap
(:mod:`uav_marl.analysis.sweep_heatmap`) and the report (:mod:`uav_marl.analysis.report`) all
read, below each of them so that none reaches into another."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from uav_marl.config import CONF_DIR

# Overrides that do not change what a job learns: pooled (seeds) or ignored (speed, outputs:
# Hydra's exclude_keys in conf/config.yaml, the one list of them).
POOLED = ("experiment.seed",)


def cosmetic_keys() -> tuple[str, ...]:
    """The keys ``conf/config.yaml`` (training) and ``conf/plan.yaml`` (planning) exclude from
    Hydra's job folder names (speed and output keys): a job differs from another by what it
    learns or plans, never by these."""
    keys: list[str] = []
    for name in ("config.yaml", "plan.yaml"):
        cfg = OmegaConf.load(Path(CONF_DIR) / name)
        keys += cfg.hydra.job.config.override_dirname.exclude_keys
    return tuple(dict.fromkeys(keys))


COSMETIC = cosmetic_keys()


def job_dirs(sweep_dir: Path) -> list[Path]:
    """Job directories of a multirun (those with ``.hydra/overrides.yaml``), in job order."""
    jobs = [p.parent.parent for p in Path(sweep_dir).glob("*/.hydra/overrides.yaml")]
    return sorted(jobs, key=lambda p: (len(p.name.split("_")[0]), p.name))


def job_overrides(job: Path) -> list[str]:
    """The command-line overrides of a job (``<job>/.hydra/overrides.yaml``)."""
    return OmegaConf.to_container(OmegaConf.load(Path(job) / ".hydra" / "overrides.yaml"))


def override_key(override: str) -> str:
    """The key an override sets: ``+env.x=1`` -> ``env.x``."""
    return override.split("=", 1)[0].lstrip("+~")


def is_ignored(key: str, pool: tuple[str, ...] = ()) -> bool:
    """Whether a swept key leaves what a job learns unchanged: seeds (pooled), speed and
    output keys (:data:`COSMETIC`), Hydra's own settings (``hydra.*``) and ``pool``'s."""
    return key in {*POOLED, *COSMETIC, *pool} or key.startswith("hydra.")


def group_name(overrides: list[str], pool: tuple[str, ...] = ()) -> str:
    """The overrides that define a group: all but those :func:`is_ignored` drops."""
    kept = [o for o in overrides if not is_ignored(override_key(o), pool)]
    return " ".join(sorted(kept)) or "(no overrides)"
