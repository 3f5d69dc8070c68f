"""The README's Layout section names every package and module there is, and what the README
says CI runs is what ``.ci/run`` runs."""

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()


def section(title: str) -> str:
    match = re.search(rf"^## {title}\n(.*?)(?=^## |\Z)", README, flags=re.S | re.M)
    assert match, f"README has no section {title!r}"
    return match.group(1)


def test_the_layout_names_every_package_and_module():
    layout = section("Layout")
    package = REPO / "uav_marl"
    missing = []
    for path in sorted(package.rglob("*.py")):
        if path.name == "__init__.py":
            folder = path.parent.relative_to(REPO).as_posix()
            if path.parent != package and f"{folder}/" not in layout:
                missing.append(f"{folder}/")
        elif path.parent == package:
            if f"uav_marl/{path.name}" not in layout:
                missing.append(f"uav_marl/{path.name}")
        elif not re.search(rf"\b{re.escape(path.name)}\b", layout):
            missing.append(path.relative_to(REPO).as_posix())
    assert not missing, f"README's Layout does not name {missing}"


def test_ci_runs_what_the_readme_says():
    ci = (REPO / ".ci" / "run").read_text()
    quick_start = section("Quick start")
    command = re.search(r'pip install -e "\.\[dev\]" && (.*?)\s+#', quick_start).group(1)
    assert f'pip install -e ".[dev]" && {command}' in ci
    for claim in ("pytest -m slow", "pytest -m netsim", "ruff check .", "ruff format --check ."):
        assert claim in section("Development") and claim in ci, claim


def test_the_presets_table_quotes_what_the_preset_files_set():
    """Every ``key=value`` the README's presets table quotes is what ``experiment=<name>``
    composes to, and every preset in ``conf/experiment/`` has a row saying whether it worked."""
    from omegaconf import OmegaConf

    from tests.helpers import compose_config

    rows = [line for line in section("Presets").splitlines() if line.startswith("| `")]
    names = {re.match(r"\| `(\w+)`", row).group(1): row for row in rows}
    presets = {path.stem for path in (REPO / "conf" / "experiment").glob("*.yaml")}
    assert set(names) == presets, set(names) ^ presets
    wrong = []
    for name, row in names.items():
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        assert len(cells) == 4 and cells[3], f"{name}: a row is name | what | sets | worked"
        quoted = re.findall(r"`([\w.]+)=([^`]+)`", cells[2])
        assert quoted, f"{name} quotes no key=value"
        cfg = OmegaConf.structured(compose_config(f"experiment={name}"))
        for key, text in quoted:
            value = OmegaConf.select(cfg, key, throw_on_missing=True)
            want = yaml_value(text)
            same = (
                abs(float(value) - float(want)) < 1e-9
                if isinstance(want, float | int) and not isinstance(want, bool)
                else value == want
            )
            if not same:
                wrong.append(f"{name}: README says {key}={text}, the preset has {value!r}")
    assert not wrong, wrong


def yaml_value(text: str):
    """A quoted value as YAML reads it (``true`` -> True, ``3000`` -> 3000)."""
    import yaml

    return yaml.safe_load(text)


def test_the_front_page_is_a_front_page():
    """200 lines at most, and every docs page it links to exists."""
    assert len(README.splitlines()) <= 200
    missing = [
        link
        for link in re.findall(r"\]\(((?:docs|benchmarks|pretrained)/[^)#]+)", README)
        if not (REPO / link).exists()
    ]
    assert not missing, missing
