"""Bundled data: example key frames and icons."""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent


def examples_dir() -> Path:
    """Folder holding the bundled example key frames (``*_ref.svg`` / ``*_def.svg``)."""
    return _HERE / "examples"


def example_pairs() -> dict[str, tuple[Path, Path]]:
    """Bundled pose pairs by name: ``{"simple": (ref.svg, def.svg), ...}``, sorted by name."""
    pairs: dict[str, tuple[Path, Path]] = {}
    for ref in sorted(examples_dir().glob("*_ref.svg")):
        name = ref.name[: -len("_ref.svg")]
        deformed = ref.with_name(f"{name}_def.svg")
        if deformed.exists():
            pairs[name] = (ref, deformed)
    return pairs


def icons_dir() -> Path:
    """Folder holding the application icons."""
    return _HERE / "icons"
