"""SVG import and export (pipeline steps 1 and 14); see ``docs/svg.md``.

* :func:`read_svg` / :func:`parse_svg` -> :class:`~toonrig.core.drawing.Drawing`
* :func:`svg_bytes` / :func:`write_svg`: the source document with only geometry changed.
"""

from .reader import parse_svg, read_svg
from .writer import svg_bytes, write_svg

__all__ = ["parse_svg", "read_svg", "svg_bytes", "write_svg"]
