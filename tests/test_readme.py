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
    for claim in ("pytest -m slow", "ruff check .", "ruff format --check ."):
        assert claim in section("Development") and claim in ci, claim
