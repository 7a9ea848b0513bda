"""Where the shipped scenario files live."""

from __future__ import annotations

from pathlib import Path

#: The repository's ``configs/`` folder (the package is installed editable, as the README does).
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"

#: The paper's four cases, in the order of the paper's figures.
PAPER_CASES: tuple[str, ...] = ("paper_fig5", "paper_fig6a", "paper_fig6b", "paper_fig6c")


def config_path(name: str | Path) -> Path:
    """Resolve a config given as a path, or as a name in ``configs/`` (with or without ``.yaml``)."""
    path = Path(name)
    if path.exists():
        return path
    for candidate in (CONFIG_DIR / path, CONFIG_DIR / f"{path}.yaml"):
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f"no scenario file {str(name)!r} (looked in the current folder and in {CONFIG_DIR})")
