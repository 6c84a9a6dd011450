"""Write docs/parameters.md from the ``#:`` comments and section headers of core/config.py.

Run ``python tools/make_parameters_doc.py`` after changing ``Config``; a test checks that every
field is documented.
"""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

from toonrig.core.config import Config

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    source = (ROOT / "core" / "config.py").read_text().splitlines()
    defaults = Config()
    doc: dict[str, str] = {}
    section_of: dict[str, str] = {}
    section = "General"
    pending: list[str] = []
    for line in source:
        stripped = line.strip()
        head = re.match(r"# --- (.+?) -+$", stripped)
        if head:
            section = head.group(1)
            pending = []
            continue
        if stripped.startswith("#:"):
            pending.append(stripped[2:].strip())
            continue
        field = re.match(r"(\w+): [^=]+= (.+?)(\s+#\s*(.*))?$", stripped)
        if field and field.group(1) in {f.name for f in fields(Config)}:
            text = " ".join(pending) or (field.group(4) or "")
            doc[field.group(1)] = text
            section_of[field.group(1)] = section
            pending = [] if not stripped.endswith(",") else pending
        elif not stripped.startswith("#"):
            pending = []
    out = ["# Parameters", "",
           "Every parameter and tolerance of toonrig is a field of the frozen "
           "`toonrig.core.config.Config`. Set them in the app's Solve panel (Advanced settings), ",
           "or on the command line with `toonrig rig … --set NAME=VALUE`. Distances in *units* "
           "are in the solver's normalised space, where the reference drawing's diagonal is "
           "`scale_size` (100 by default, so 1 unit = 1 % of the diagonal).", "",
           "This page is generated from `core/config.py` by `tools/make_parameters_doc.py`.", ""]
    current = None
    for f in fields(Config):
        if section_of.get(f.name) != current:
            current = section_of.get(f.name)
            out += ["", f"## {current}", "", "| name | default | meaning |", "|---|---|---|"]
        value = getattr(defaults, f.name)
        out.append(f"| `{f.name}` | `{value!r}` | {doc.get(f.name, '')} |")
    (ROOT / "docs" / "parameters.md").write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
