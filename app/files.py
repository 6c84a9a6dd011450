"""Opening key frames: the SVG loader, telling reference from deformed, recent files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QSettings

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing

LoaderFn = Callable[[Path, Config], Drawing]
#: Entries kept in File > Recent Files.
MAX_RECENT = 10
SVG_FILTER = "SVG drawings (*.svg *.svgz);;All files (*)"
#: Words in a file name that mark the deformed key frame of a pair.
DEFORMED_WORDS = ("def", "deformed", "target", "pose")


def default_loader() -> LoaderFn:
    """The real SVG reader, imported on first use."""
    from toonrig.core.svg import read_svg

    return read_svg  # type: ignore[no-any-return]


def order_pair(paths: list[str]) -> tuple[str, str]:
    """(reference, deformed) from two paths: a name with "ref" first, one with "def" second,
    else in sorted order."""
    a, b = sorted(paths[:2])
    stem_a, stem_b = Path(a).stem.lower(), Path(b).stem.lower()
    if "ref" in stem_b and "ref" not in stem_a:
        return b, a
    if any(k in stem_a for k in DEFORMED_WORDS) and "ref" not in stem_a:
        return b, a
    return a, b


def recent_entries(settings: QSettings) -> list[tuple[str, str]]:
    """Recent (reference, deformed) pairs, newest first (``""`` for a missing side)."""
    raw = settings.value("recent", "[]")
    try:
        items = json.loads(raw if isinstance(raw, str) else "[]")
        return [(str(a), str(b)) for a, b in items][:MAX_RECENT]
    except (ValueError, TypeError):
        return []


def add_recent(settings: QSettings, ref: str, deformed: str) -> None:
    """Put a pair first in the recent list; a pair replaces entries with only one side of it."""
    if not (ref or deformed):
        return
    entries = [e for e in recent_entries(settings)
               if e != (ref, deformed) and not (not e[1] and e[0] == ref)
               and not (not e[0] and e[1] == deformed)]
    entries.insert(0, (ref, deformed))
    settings.setValue("recent", json.dumps(entries[:MAX_RECENT]))
