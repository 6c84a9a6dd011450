"""Messages of the ``toonrig`` command line that tell the user what to do instead.

Pure functions (no argparse, nothing heavy imported), so :mod:`toonrig.core.cli` stays about
wiring; see ``docs/cli.md`` "Messages".
"""

from __future__ import annotations

import difflib
import hashlib
from collections.abc import Iterable, Sequence
from pathlib import Path


def closest(word: str, choices: Iterable[str], n: int = 3, cutoff: float = 0.6) -> list[str]:
    """Up to ``n`` of ``choices`` that look like ``word``, best first.

    Choices that start with ``word`` (``samples`` -> ``samples_per_curve``) come first, then
    those that contain it (``max_samples``), then the ``difflib`` matches above ``cutoff``
    (``0`` gives the ``n`` nearest, however far).
    """
    pool = list(choices)

    def ratio(c: str) -> float:
        return difflib.SequenceMatcher(None, word, c).ratio()

    inside = sorted((c for c in pool if word and word in c),
                    key=lambda c: (not c.startswith(word), -ratio(c)))
    near = [c for c in sorted(pool, key=ratio, reverse=True) if ratio(c) >= cutoff]
    return list(dict.fromkeys(inside + near))[:n]


def did_you_mean(found: Sequence[str], quote: str = "'") -> str:
    """``" (did you mean 'rig'?)"``, ``" (did you mean 'a', 'b' or 'c'?)"`` or ``""``."""
    if not found:
        return ""
    names = [f"{quote}{f}{quote}" for f in found]
    listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
    return f" (did you mean {listed}?)"


def unknown_command(word: str, commands: Sequence[str]) -> str:
    """``unknown command 'rigg' (did you mean 'rig'?); ...``."""
    hint = did_you_mean(closest(word, commands, n=1, cutoff=0.5))
    return (f"unknown command {word!r}{hint}; the commands are {', '.join(commands)}, or give "
            "two SVG files to open them in the app (see 'toonrig --help')")


def version() -> str:
    """The installed toonrig's version (``"unknown"`` when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    try:
        return installed("toonrig")
    except PackageNotFoundError:
        return "unknown"


def same_drawing(a: str | Path, b: str | Path) -> str | None:
    """Why ``a`` and ``b`` are the same key frame (``None`` if they differ or cannot be read).

    Same file (also through links), or two files with identical bytes.
    """
    pa, pb = Path(a), Path(b)
    try:
        if pa.samefile(pb):
            return "are the same file"
        if pa.stat().st_size == pb.stat().st_size and _digest(pa) == _digest(pb):
            return "have identical contents"
    except OSError:
        return None  # the reader will say what is wrong with them
    return None


def _digest(path: Path) -> bytes:
    h = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
    return h.digest()


def same_drawing_message(a: str, b: str, why: str) -> str:
    """The refusal for ``toonrig rig A A``."""
    return (f"{a} and {b} {why}: nothing moves between the two key frames, so there is nothing "
            "to rig (give the deformed pose as the second file, or pass --allow-same to rig "
            "it anyway)")


def too_many_frames(inbetweens: int, limit: int) -> str:
    """The refusal for ``--inbetweens`` over ``--max-inbetweens``."""
    return (f"--inbetweens {inbetweens} would write {inbetweens + 2} files, more than the limit "
            f"of {limit} in-betweens (the max_inbetweens setting); pass "
            f"--max-inbetweens {inbetweens} to write them anyway")


def ignored_options(given: dict[str, bool], output: str) -> list[str]:
    """Warnings for options that do nothing for the chosen output.

    Parameters
    ----------
    given : dict
        ``{"--size": True, "--fps": False, ...}``: which options the user gave.
    output : str
        ``"svg"``, ``"png"``, ``"gif"``, ``"lottie"`` or ``"animated-svg"``.
    """
    does = {"--size": ("png", "gif", "lottie"), "--fps": ("gif", "lottie", "animated-svg")}
    what = {"--size": "the size of PNG, GIF and Lottie output",
            "--fps": "the frame rate of GIF, Lottie and animated SVG"}
    out = []
    for option, on in given.items():
        if on and output not in does.get(option, (output,)):
            label = {"animated-svg": "animated SVG", "lottie": "Lottie"}.get(output,
                                                                           output.upper())
            out.append(f"warning: {option} does nothing for {label} output "
                       f"(it sets {what[option]})")
    return out


def pose_format(output: str) -> str | None:
    """``"svg"`` or ``"png"`` from the output's suffix; ``None`` for anything else."""
    suffix = Path(output).suffix.lower()
    return {".svg": "svg", ".png": "png"}.get(suffix)


def pose_format_message(output: str) -> str:
    """The refusal for ``pose -o frame.gif`` and the like."""
    suffix = Path(output).suffix or "(no suffix)"
    hint = (" (an animation is 'toonrig export RIG -o DIR --inbetweens K --format gif')"
            if suffix.lower() == ".gif" else "")
    return f"{output}: pose writes .svg or .png files, not {suffix}{hint}"
