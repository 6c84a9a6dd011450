"""The ``toonrig`` command line (DESIGN "Command line"); see ``docs/cli.md``.

* ``toonrig`` / ``toonrig REF.svg DEF.svg`` — the app (imported lazily).
* ``toonrig rig REF.svg KEY.svg [KEY.svg ...] -o out.rig.json [--corrections FILE.json] [...]``
* ``toonrig rig --from RIG -o out.rig.json [--corrections FILE.json]`` — re-solve a rig
* ``toonrig export RIG -o DIR [--inbetweens K] [--loop] [--easing E] [--clusters] [--format …]``
* ``toonrig export RIG -o anim.json --format lottie|animated-svg --inbetweens K [--fps F --loop L]``
* ``toonrig pose RIG --t T -o out.svg|out.png``
* ``toonrig batch MANIFEST.csv [--jobs N | --scheduler ADDRESS]`` (``core/batch``, docs/batch.md)

Nothing heavy (numpy, scipy, cvxpy, Qt) is imported at module level, so ``--help`` is fast.
Errors print one line, ``toonrig: error: <message>``, and exit non-zero; outputs are atomic.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import cli_messages as msg
from .config import DEFAULT_CONFIG as _D
from .errors import ToonrigError
from .progress import ProgressDisplay
from .quiet import library_warnings

PROG = "toonrig"
COMMANDS = ("rig", "export", "pose", "batch")
EASING_NAMES = ("linear", "ease-in", "ease-out", "ease-in-out")  # = interpolate.EASINGS
DEFAULT_FPS = 12.0  # = app.render.DEFAULT_FPS
#: ``toonrig export RIG --loop`` alone: the keys cycle back to the reference.
CYCLE = "cycle"


class UsageError(Exception):
    """A bad command-line argument (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: ``toonrig: error: <message>``."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


class _Version(argparse.Action):
    """``--version``: looks the installed version up only when asked (``importlib.metadata``
    costs ~0.05-0.1 s of every command's start-up otherwise)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS,
                 default: Any = argparse.SUPPRESS, help: str | None = None) -> None:
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0,
                         help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        print(f"{PROG} {msg.version()}")
        parser.exit()


def _say(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _easing_list(text: str) -> tuple[str, ...]:
    names = tuple(part.strip() for part in text.split(","))
    for name in names:
        if name not in EASING_NAMES:
            raise argparse.ArgumentTypeError(f"unknown easing {name!r} (choose from "
                                             f"{', '.join(EASING_NAMES)})")
    return names


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected K or K,K,... (whole numbers), got {text!r}"
                                         ) from None
    if any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return values


def _build_parsers() -> tuple[_Parser, _Parser]:
    main = _Parser(
        prog=PROG,
        description="Rig two independently drawn SVG key frames and in-between them.",
        epilog="With no command, or with REF.svg DEF.svg, toonrig opens the app. "
               "Run 'toonrig COMMAND --help' for a command's options.",
    )
    main.add_argument("-V", "--version", action=_Version, help="print toonrig's version and exit")
    sub = main.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser,
                              help=f"{', '.join(COMMANDS)} (COMMAND --help for its options)")

    rig = sub.add_parser("rig", help="solve correspondence, handles and weights; write a rig",
                         description="Solve one rig from a reference and one or more key "
                                     "frames and write *.rig.json.")
    rig.add_argument("reference", metavar="REF.svg", nargs="?", help="reference key frame")
    rig.add_argument("deformed", metavar="KEY.svg", nargs="*",
                     help="the other key frames, in time order (one or more)")
    rig.add_argument("--corrections", metavar="FILE.json",
                     help="corrections (pins, together, apart, lock, parent, names; see "
                          "docs/rig-file.md) the solve must respect")
    rig.add_argument("--from", dest="from_rig", metavar="RIG",
                     help="re-solve this rig: its key frames, settings and corrections "
                          "(--corrections replaces them; options given here override). When "
                          "nothing the solve depends on changed (only the timing, names or "
                          "added parents), its solve is reused, not repeated")
    rig.add_argument("--no-reuse", action="store_true",
                     help="with --from: always solve again, even if nothing changed")
    _add_allow_outside(rig)
    rig.add_argument("-o", "--output", required=True, type=_output, metavar="OUT.rig.json",
                     help="rig file to write")
    rig.add_argument("--samples-per-curve", type=int, metavar="K",
                     help=f"samples per curve (default {_D.samples_per_curve})")
    rig.add_argument("--iterations", type=int, metavar="N",
                     help=f"solver iterations (default {_D.iterations})")
    rig.add_argument("--seed", type=int, metavar="S", help=f"random seed (default {_D.seed})")
    rig.add_argument("--label-cost", type=float, metavar="X",
                     help=f"cost per handle; more gives fewer handles (default {_D.label_cost:g})")
    rig.add_argument("--smooth-weight", type=float, metavar="X",
                     help="Potts smoothness between neighbouring samples "
                          f"(default {_D.smooth_weight:g})")
    rig.add_argument("--weight-smoothness", type=float, metavar="X",
                     help="smoothness of the skinning weights; 0 = thesis "
                          f"(default {_D.weight_smoothness:g})")
    rig.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="set any other parameter (a field of toonrig's Config, see "
                          "docs/parameters.md); repeatable")
    rig.add_argument("--max-handles", type=int, metavar="K", dest="max_handles_per_point",
                     help="at most K handles influence a point (default: no cap)")
    rig.add_argument("--allow-same", action="store_true",
                     help="rig even when a key is the same drawing as the reference")
    rig.add_argument("--loop", action="store_true",
                     help="the keys form a cycle: the last key goes back to the reference "
                          "(saved in the rig; export and pose follow it)")
    rig.add_argument("--easings", metavar="E[,E...]", type=_easing_list,
                     help="easing of each segment between keys, saved in the rig: "
                          + ", ".join(EASING_NAMES) + " (one for all, or one per segment)")
    rig.add_argument("--segment-inbetweens", metavar="K[,K...]", type=_int_list,
                     help="in-betweens of each segment, saved in the rig (one for all, or one "
                          "per segment; export uses them when --inbetweens is not given)")
    rig.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")

    export = sub.add_parser("export", help="write in-between frames (SVG, PNG, GIF) or one "
                            "animation (Lottie, animated SVG)",
                            description="Write every key and K in-betweens between consecutive "
                            "keys as one numbered sequence (two keys: t = i/(K+1), i = 0..K+1); "
                            "lottie and animated-svg write them as one animation file.")
    export.add_argument("rig", metavar="RIG", help="a *.rig.json file")
    export.add_argument("-o", "--output", required=True, type=_output, metavar="DIR",
                        help="output folder (created if missing); for lottie and animated-svg "
                             "the file to write (or a folder to write animation.json/.svg in)")
    export.add_argument("--inbetweens", type=_positive_int, metavar="K",
                        help="frames between two consecutive keys (at most --max-inbetweens; "
                             "default: the rig's own, 8 unless set by 'toonrig rig')")
    export.add_argument("--max-inbetweens", type=_positive_int, metavar="K",
                        default=_D.max_inbetweens,
                        help="refuse more in-betweens than this, so a typo cannot fill the disk "
                             f"(default {_D.max_inbetweens})")
    export.add_argument("--easing", choices=EASING_NAMES, default=None,
                        help="timing of the in-betweens: " + ", ".join(EASING_NAMES)
                             + " (default: the rig's, linear unless set by 'toonrig rig')")
    export.add_argument("--clusters", action="store_true",
                        help="also write clusters.svg (each handle's curves in its colour)")
    export.add_argument("--format", choices=("svg", "png", "gif", "lottie", "animated-svg"),
                        default="svg", help="frame_NNNN.svg, frame_NNNN.png, one animation.gif, "
                        "one Lottie JSON or one animated (SMIL) SVG")
    export.add_argument("--size", type=int, metavar="PX", default=None,
                        help="longer side in pixels for png/gif/lottie (default: the SVG's size)")
    export.add_argument("--fps", type=float, default=None,
                        help=f"frame rate of gif/lottie/animated-svg (default {DEFAULT_FPS:g})")
    export.add_argument("--loop", nargs="?", const=CYCLE, default=None,
                        choices=("loop", "once", "bounce", CYCLE), metavar="HOW",
                        help="--loop alone (after RIG): cycle, the last key goes back to the "
                             "reference (the frames then loop without a repeated frame); "
                             "--loop loop|once|bounce: how lottie/animated-svg play (default "
                             "loop)")
    export.add_argument("--posed", action="store_true",
                        help="animate to the pose saved in the rig instead of the solved pose")
    export.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _add_allow_outside(export)

    pose = sub.add_parser("pose", help="write one frame at time t",
                          description="Write the frame at time T (0 = reference, k = key k) as "
                                      "SVG or PNG (by the output's suffix).")
    pose.add_argument("rig", metavar="RIG", help="a *.rig.json file")
    pose.add_argument("--t", type=float, required=True, metavar="T",
                      help="time in [0, N-1] for a rig of N keys ([0, 1] for two; up to N "
                           "with --loop)")
    pose.add_argument("--loop", action="store_true",
                      help="the keys form a cycle: T in (N-1, N] goes back to the reference")
    pose.add_argument("-o", "--output", required=True, type=_output, metavar="OUT.svg",
                      help="file to write: .svg, or .png for a picture")
    pose.add_argument("--size", type=int, metavar="PX", default=None,
                      help="longer side in pixels for .png (default: the SVG's size)")
    pose.add_argument("--easing", choices=EASING_NAMES, default=None,
                      help="timing: " + ", ".join(EASING_NAMES) + " (default: the rig's, "
                           "linear unless set by 'toonrig rig')")
    pose.add_argument("--posed", action="store_true",
                      help="interpolate to the pose saved in the rig instead of the solved pose")
    pose.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _add_allow_outside(pose)

    from .batch.command import add_batch_parser

    add_batch_parser(sub)

    app = _Parser(prog=PROG, description="Open the toonrig app (with the bundled example if no "
                  "files are given).", add_help=False)
    app.add_argument("reference", nargs="?", metavar="REF.svg", help="reference key frame")
    app.add_argument("deformed", nargs="?", metavar="DEF.svg", help="deformed key frame")
    app.add_argument("more", nargs="*", metavar="KEY.svg",
                     help="further key frames: one rig over all of them (issue 14)")
    return main, app


def _add_allow_outside(parser: _Parser) -> None:
    parser.add_argument("--allow-outside", action="store_true",
                        help="let the rig name SVGs outside its own folder (only for rig files "
                             "you trust)")


def _config(args: argparse.Namespace, base: Any = None) -> Any:
    from .config import Config

    names = ("samples_per_curve", "iterations", "seed", "label_cost", "smooth_weight",
             "weight_smoothness", "max_handles_per_point")
    changes: dict[str, Any] = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    for item in getattr(args, "set", []):
        changes.update(_parse_setting(item))
    try:
        return Config(**changes) if base is None else base.replace(**changes)
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None


def _parse_setting(item: str) -> dict[str, Any]:
    """``NAME=VALUE`` for a Config field (see :func:`toonrig.core.config.parse_setting`)."""
    from .config import parse_setting

    try:
        return parse_setting(item)
    except ValueError as exc:
        raise UsageError(f"--set {exc}") from None


def _output(text: str) -> str:
    """``-o``: not empty (an empty path would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return text


def _rig_inputs(args: argparse.Namespace) -> tuple[Any, Any, list[Any], Any, Any, Any]:
    """``(config, reference, keys, corrections, timing, old rig)`` from the arguments (or
    ``--from``; the old rig is ``None`` without it)."""
    from .corrections import (
        EMPTY,
        CorrectionsError,
        check_curves,
        check_keys,
        fill_locks,
        load_corrections,
    )

    corrections = EMPTY if args.corrections is None else load_corrections(args.corrections)
    if args.from_rig is not None:
        if args.reference is not None:
            raise UsageError("give either REF.svg KEY.svg ... or --from RIG, not both")
        from .rigfile import load_rig

        old = load_rig(args.from_rig, allow_outside=args.allow_outside)
        config = _config(args, old.config)
        reference, keys = old.reference, list(old.drawings[1:])
        if args.corrections is None:
            corrections = old.corrections
        check_curves(corrections, reference)
        check_keys(corrections, len(keys) + 1)
        corrections = fill_locks(corrections, reference, old.curve_handles(),
                                 old.result.handles)
        return config, reference, keys, corrections, _timing(args, old.timing, len(keys)), old
    if args.reference is None or not args.deformed:
        raise UsageError("the following arguments are required: REF.svg KEY.svg "
                         "(one or more keys; or --from RIG)")
    config = _config(args)
    if not args.allow_same:
        for key in args.deformed:
            same = msg.same_drawing(args.reference, key)
            if same is not None:
                raise UsageError(msg.same_drawing_message(args.reference, key, same))
    from .svg import read_svg

    reference = read_svg(args.reference, config)
    keys = [read_svg(key, config) for key in args.deformed]
    try:
        check_curves(corrections, reference)
        check_keys(corrections, len(keys) + 1)
    except CorrectionsError as exc:  # name the file the user gave
        if args.corrections is None:
            raise
        raise CorrectionsError(f"{args.corrections}: {exc}") from None
    from .timeline import DEFAULT_TIMING

    return config, reference, keys, corrections, _timing(args, DEFAULT_TIMING, len(keys)), None


def _timing(args: argparse.Namespace, base: Any, n_keys: int) -> Any:
    """The rig's timing: ``base`` with ``--loop``, ``--easings``, ``--segment-inbetweens``."""
    from dataclasses import replace

    from .timeline import n_segments

    loop = base.loop or args.loop
    segments = n_segments(n_keys + 1, loop)
    changes: dict[str, Any] = {"loop": loop}
    for option, name, values in (("--easings", "easings", args.easings),
                                 ("--segment-inbetweens", "inbetweens",
                                  args.segment_inbetweens)):
        if values is None:
            continue
        if len(values) == 1:
            values = values * segments
        if len(values) != segments:
            raise UsageError(f"{option}: {len(values)} values for {segments} segments "
                             "(give one for all, or one per segment)")
        changes[name] = tuple(values)
    return replace(base, **changes)


def _rig_input_paths(args: argparse.Namespace) -> tuple[str, ...]:
    """Every file ``toonrig rig`` reads, so its output can never replace one of them."""
    names = ("reference", "from_rig", "corrections")
    single = tuple(str(getattr(args, n)) for n in names if getattr(args, n, None) is not None)
    return single + tuple(str(k) for k in (getattr(args, "deformed", None) or ()))


def _cmd_rig(args: argparse.Namespace) -> int:
    from .atomic import check_writable

    # Bad inputs and an unwritable output fail at once, before the solver is even imported.
    config, reference, keys, corrections, timing, old = _rig_inputs(args)
    check_writable(args.output, inputs=_rig_input_paths(args))
    if old is not None and not args.no_reuse:  # --from, nothing the solve uses changed
        from .rigreuse import reuse_solve

        same = reuse_solve(old, config, corrections, timing)
        if same is not None:
            from .rigfile import save_rig

            path = save_rig(same, args.output)
            if not args.quiet:
                _say(f"wrote {path} (the settings, pins, together/apart and locks are those "
                     "the rig was solved with: its solve is reused, not repeated)")
            return 0
    from .rig import build_key_rig
    from .rigfile import save_rig
    from .solver.graphcut import resolve_backend
    from .solver.keys import iter_solve_keys

    backend_note = resolve_backend(config.graphcut_backend)[1]  # gco asked for, missing: error
    with ProgressDisplay(enabled=not args.quiet) as display:
        if backend_note and not args.quiet:
            display.say(f"note: {backend_note}")
        if not args.quiet:
            for drawing in (reference, *keys):
                for warning in drawing.warnings:
                    display.say(f"warning: {warning}")  # the reader's warnings name the file
            targets = ", ".join(f"{k.name} ({k.n_curves} curves)" for k in keys)
            display.say(f"solving {reference.name} ({reference.n_curves} curves) -> {targets}")
            if not corrections.is_empty:
                display.say(f"with {corrections.count} corrections")
        solving = display.part(0.0, SOLVE_SHARE)
        many = len(keys) > 1

        def inside_stage(event: Any) -> None:  # solver.progress.Progress, between snapshots
            total = event.iterations or config.iterations
            solving(event.overall, event.stage, f"iteration {event.iteration + 1}/"
                    f"{total}, {event.fraction:.0%} of {event.stage}")

        generator = iter_solve_keys(reference, keys, config, corrections=corrections,
                                    progress=inside_stage if display.enabled else None)
        while True:
            try:
                snap = next(generator)
            except StopIteration as stop:
                solved = stop.value
                break
            energy = "" if snap.energy != snap.energy else f", energy {snap.energy:.6g}"
            which = f"key {snap.key}/{snap.n_keys - 1}, " if many else ""
            solving(snap.progress, snap.stage, f"{which}iteration {snap.iteration + 1}/"
                    f"{snap.iterations}, {len(snap.handles)} handles{energy}")
        if solved is None:  # pragma: no cover - no cancel here
            raise ToonrigError("the solve was cancelled")
        result = solved.results[0]
        if result.samples_per_curve and result.samples_per_curve < config.samples_per_curve:
            display.say(f"warning: sampled {result.samples_per_curve} points per curve instead "
                        f"of {config.samples_per_curve} to stay within {config.max_samples} "
                        "samples (the max_samples setting)")
        for k, pair in enumerate(solved.results, start=1):  # even with -q: the user asked
            for line in pair.unsatisfied:
                which = f"key {k}: " if many else ""
                display.say(f"warning: correction not satisfied: {which}{line}")
        if many and not args.quiet:
            display.say(f"{solved.n_handles} handles over {solved.n_keys} keys (the pairs "
                        f"alone: {', '.join(map(str, solved.pairwise_handles))})")
        display.update(SOLVE_SHARE, "weights", f"skinning weights for {result.n_handles} handles")
        rig = build_key_rig(reference, keys, solved, config, corrections, timing)
        for warning in rig.warnings:  # shown even with -q: the rig is worse than it should be
            display.say(f"warning: {warning}")
        path = save_rig(rig, args.output)
        display.update(1.0, "saved")
    if not args.quiet:
        _say(f"wrote {path}")
        from .safepaths import inside

        svgs = [d.source for d in rig.drawings if d.source is not None]
        if not all(inside(Path(svg), path.parent) for svg in svgs):
            _say(f"warning: {path.name} names SVGs outside its folder; 'toonrig export' and "
                 "'toonrig pose' will need --allow-outside (or move the rig beside them)")
    return 0


#: Share of ``toonrig rig``'s progress bar taken by the solve (the weights QP takes the rest).
SOLVE_SHARE = 0.8


def _progress(display: ProgressDisplay, what: str):  # -> Progress | None
    if not display.enabled:
        return None

    def report(done: int, total: int) -> None:
        display.update(done / max(total, 1), what, f"{done}/{total}")

    return report


def _ignored(args: argparse.Namespace, output: str) -> None:
    if not getattr(args, "quiet", False):
        given = {"--size": args.size is not None, "--fps": getattr(args, "fps", None) is not None}
        for line in msg.ignored_options(given, output):
            _say(line)


def _target(rig: Any, posed: bool) -> Any:
    """The animator's pose with ``--posed`` (reference -> pose), else ``None``: the keys.
    Over many keys ``None`` always: the keys' timeline (see :func:`_posed`)."""
    if rig.n_keys > 2:
        return None
    if posed and rig.pose is None:
        raise ToonrigError(f"{Path(str(rig.reference.source)).name}: the rig holds no pose "
                           "(make one in the app), drop --posed")
    return rig.pose if posed else None


def _posed(rig: Any, posed: bool) -> Any:
    """Over many keys: the rig through the animator's posed keys and breakdowns with
    ``--posed``, else through the solved keys only."""
    from dataclasses import replace

    from .keyposes import EMPTY_POSES

    if rig.n_keys <= 2:
        return rig
    if posed and not rig.posed_keys.used():
        raise ToonrigError(f"{Path(str(rig.reference.source)).name}: the rig holds no posed "
                           "keys (pose them in the app), drop --posed")
    return rig if posed else replace(rig, posed_keys=EMPTY_POSES)


def _cycled(rig: Any, cycle: bool) -> Any:
    """The rig with its timing looping back to the reference when ``cycle``."""
    if not cycle or rig.timing.loop:
        return rig
    from dataclasses import replace

    return replace(rig, timing=replace(rig.timing, loop=True))


def _inputs(args: argparse.Namespace, rig: Any) -> tuple[Any, ...]:
    """The files an export must never replace: the rig file and every key's SVG."""
    return (args.rig, *(d.source for d in rig.drawings))


#: ``--size`` (pixels, the longer side) and ``--fps`` accepted: beyond them an image would not
#: fit in memory (or Qt), and a frame rate would not fit the formats' delays (GIF's 1/100 s).
MAX_SIZE = 16_384
MIN_FPS, MAX_FPS = 0.01, 1000.0


def _check_size(size: int | None) -> None:
    if size is not None and not 1 <= size <= MAX_SIZE:
        raise UsageError(f"--size must be 1 to {MAX_SIZE} pixels, got {size}")


def _cmd_export(args: argparse.Namespace) -> int:
    _check_size(args.size)
    if args.fps is not None and not MIN_FPS <= args.fps <= MAX_FPS:
        raise UsageError(f"--fps must be {MIN_FPS:g} to {MAX_FPS:g} frames a second, "
                         f"got {args.fps:g}")
    if args.inbetweens is not None and args.inbetweens > args.max_inbetweens:
        raise UsageError(msg.too_many_frames(args.inbetweens, args.max_inbetweens))
    cycle = args.loop == CYCLE
    args.loop = "loop" if args.loop in (None, CYCLE) else args.loop
    if args.loop != "loop" and args.format not in ("lottie", "animated-svg"):
        raise UsageError(f"--loop {args.loop} is for lottie and animated-svg; for frames give "
                         "--loop alone (a cycle back to the reference)")
    _ignored(args, args.format)
    args.fps = DEFAULT_FPS if args.fps is None else args.fps
    from .exportset import check_set, export_folder
    from .rigfile import load_rig

    rig = load_rig(args.rig, allow_outside=args.allow_outside)
    if cycle and args.posed and rig.n_keys <= 2:
        raise UsageError("--loop (a cycle through the keys) and --posed (the reference to the "
                         "saved pose) do not go together")
    rig = _posed(_cycled(rig, cycle), args.posed)
    target = _target(rig, args.posed)
    if args.inbetweens is None and max(rig.timing.inbetweens, default=0) > args.max_inbetweens:
        raise UsageError(msg.too_many_frames(max(rig.timing.inbetweens), args.max_inbetweens))
    if args.format in ("lottie", "animated-svg"):
        return _export_animation(args, rig, target)
    with export_folder(args.output) as folder:  # locked; removed again if the export fails
        # Nothing the export replaces or removes may be one of its inputs.
        check_set(folder, args.format, ["clusters.svg"] if args.clusters else [],
                  _inputs(args, rig))
        with ProgressDisplay(enabled=not args.quiet) as display:
            summary = _export_into(args, rig, target, folder, display)
    if not args.quiet:
        _say(f"wrote {summary} in {folder}")
    return 0


def _export_into(args: argparse.Namespace, rig: Any, target: Any, folder: Path,
                 display: ProgressDisplay) -> str:
    from . import export

    if args.clusters:
        path = export.write_clusters_svg(rig, folder / "clusters.svg")
        if not args.quiet:
            display.say(f"wrote {path}")
    progress = _progress(display, f"{args.format.upper()} frames")
    if args.format == "svg":
        written = export.export_svg_frames(rig, folder, args.inbetweens, args.easing, target,
                                           progress)
        summary = f"{len(written)} SVG frames"
    else:
        try:
            from toonrig.app import render
        except ImportError as exc:
            raise ToonrigError(f"PNG/GIF export needs Qt ({exc})") from None
        if args.format == "png":
            written = render.export_png_frames(rig, folder, args.inbetweens, args.easing,
                                               target, args.size, progress)
            summary = f"{len(written)} PNG frames"
        else:
            gif = render.export_gif(rig, folder / "animation.gif", args.inbetweens,
                                    args.easing, target, args.size, args.fps, progress)
            summary = f"{gif}"
    return summary


def _export_animation(args: argparse.Namespace, rig: Any, target: Any) -> int:
    """``--format lottie|animated-svg``: one file.

    ``-o`` names the file when it ends in the format's extension (``.json`` / ``.svg``); anything
    else is a folder (created if missing, as for frames) that gets ``animation.json`` /
    ``animation.svg`` (and ``clusters.svg``), so a batch job's export folder works as is.
    """
    from .animation import ANIMATION_NAMES

    path = Path(args.output)
    if path.suffix.lower() == Path(ANIMATION_NAMES[args.format]).suffix and not path.is_dir():
        return _write_animation_file(args, rig, target, path)
    from .exportset import export_folder

    with export_folder(path) as folder:  # locked; removed again if the export fails
        return _write_animation_file(args, rig, target, folder / ANIMATION_NAMES[args.format])


def _write_animation_file(args: argparse.Namespace, rig: Any, target: Any, path: Path) -> int:
    from . import export
    from .animation import animation_frames, write_animation
    from .atomic import check_writable

    inputs = _inputs(args, rig)
    check_writable(path, inputs=inputs)
    if args.clusters:
        _say_wrote(args, export.write_clusters_svg(rig, path.parent / "clusters.svg"))
    frames = animation_frames(rig, args.inbetweens, args.easing, target, fps=args.fps,
                              loop=args.loop, size=args.size)
    if args.format == "lottie" and not args.quiet:
        from .export_lottie import lottie_warnings

        for warning in lottie_warnings(frames):
            _say(f"warning: {warning}")
    written = write_animation(frames, path, args.format, inputs=inputs)
    if not args.quiet:
        rigid = int((frames.element_handle >= 0).sum())
        parts = (f", {rigid} of {frames.element_handle.size} elements as rigid parts"
                 if args.format == "lottie" else "")
        _say(f"wrote {written} ({args.format}, {frames.n_frames} frames at {args.fps:g} fps"
             f"{parts}, {written.stat().st_size} bytes)")
    return 0


def _say_wrote(args: argparse.Namespace, path: Path) -> None:
    if not args.quiet:
        _say(f"wrote {path}")


def _cmd_pose(args: argparse.Namespace) -> int:
    if not 0.0 <= args.t < float("inf"):
        raise UsageError(f"--t must be a time >= 0 (0 = the reference), got {args.t}")
    _check_size(args.size)
    kind = msg.pose_format(args.output)
    if kind is None:
        raise UsageError(msg.pose_format_message(args.output))
    _ignored(args, kind)
    from .atomic import atomic_write_bytes, check_writable
    from .export import frame_svg
    from .rigfile import load_rig

    check_writable(args.output, inputs=(args.rig,))
    rig = _posed(_cycled(load_rig(args.rig, allow_outside=args.allow_outside), args.loop),
                 args.posed)
    top = 1.0 if args.posed and rig.n_keys <= 2 else rig.t_max()
    if args.t > top:
        what = ("the saved pose" if args.posed else
                f"the rig has {rig.n_keys} keys{', looping' if rig.loop else ''}")
        raise UsageError(f"--t must be in [0, {top:g}] ({what}), got {args.t:g}")
    inputs = _inputs(args, rig)
    check_writable(args.output, inputs=inputs)
    data = frame_svg(rig, args.t, args.easing, _target(rig, args.posed))
    if kind == "png":
        try:
            from toonrig.app import render
        except ImportError as exc:
            raise ToonrigError(f"PNG output needs Qt ({exc})") from None
        data = render.png_bytes(render.render_svg(data, args.size, str(args.output)))
    path = atomic_write_bytes(args.output, data, inputs=inputs)
    if not getattr(args, "quiet", False):
        _say(f"wrote {path} (t = {args.t:g})")
    return 0


def _run_app(argv: Sequence[str], app_parser: _Parser) -> int:
    if argv and not Path(argv[0]).suffix and not Path(argv[0]).exists():
        raise UsageError(msg.unknown_command(argv[0], COMMANDS))  # e.g. "toonrig rigg a b"
    args = app_parser.parse_args(list(argv))
    more = list(getattr(args, "more", None) or [])
    for name in (args.reference, args.deformed, *more):
        if name is not None and not Path(name).is_file():
            raise ToonrigError(f"{name}: no such file")
    try:
        from toonrig.app.main import run
    except ImportError as exc:
        raise ToonrigError(f"the app is not available ({exc})") from None
    return int(run(args.reference, args.deformed, *more) or 0)


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch.command import run_batch_command

    return run_batch_command(args)


def run_command(argv: Sequence[str], parser: _Parser | None = None) -> int:
    """Run one command (``rig``, ``export``, ``pose``, ``batch``) in this process.

    What :func:`main` runs, without its error printing: bad arguments raise
    :class:`UsageError`, bad files :class:`~toonrig.core.errors.ToonrigError`. ``toonrig
    batch`` runs every job through this, so a job is exactly the command line it stands for.
    """
    args = (parser or _build_parsers()[0]).parse_args(list(argv))
    handler = {"rig": _cmd_rig, "export": _cmd_export, "pose": _cmd_pose, "batch": _cmd_batch}
    with library_warnings(bool(getattr(args, "quiet", False)), _say):
        return handler[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``toonrig`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    main_parser, app_parser = _build_parsers()
    try:
        if argv and (argv[0] in COMMANDS or argv[0] in ("-h", "--help", "-V", "--version")):
            return run_command(argv, main_parser)
        if argv and argv[0].startswith("-"):
            hint = msg.did_you_mean(msg.closest(argv[0], ("--help", "--version"), n=1))
            raise UsageError(f"unknown option {argv[0]}{hint} (see 'toonrig --help')")
        return _run_app(argv, app_parser)
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except (ToonrigError, OSError) as exc:
        for line in getattr(exc, "problems", None) or [_one_line(exc)]:  # one line per problem
            print(f"{PROG}: error: {line}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: error: interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:  # --help
        return exc.code if isinstance(exc.code, int) else 0
    except MemoryError:
        print(f"{PROG}: error: out of memory (try fewer samples per curve)", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: one line, the traceback only on request
        if os.environ.get("TOONRIG_DEBUG"):
            traceback.print_exc()
        print(f"{PROG}: error: internal error ({type(exc).__name__}: {_one_line(exc)}); "
              "set TOONRIG_DEBUG=1 for the traceback", file=sys.stderr)
        return 70


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{exc.filename}: {exc.strerror or exc}"
    else:
        text = str(exc)
    return text.splitlines()[0] if text else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
