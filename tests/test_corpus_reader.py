"""The SVG reader over the hostile corpus: clear one-line errors, bounded time, no warnings,
and nothing opened or fetched but the file itself (watched with an audit hook)."""

from __future__ import annotations

import sys
import sysconfig
import time
import warnings
from pathlib import Path

import pytest

from toonrig.core.config import DEFAULT_CONFIG, Config
from toonrig.core.errors import LimitError, SvgError, ToonrigError
from toonrig.core.svg import parse_svg, read_svg

sys.path.insert(0, str(Path(__file__).parent / "corpus"))
import make_corpus  # noqa: E402

#: Seconds the reader may take on any corpus file.
#: CPU seconds one read may use: bounds work, not the machine's load (wall-clock time on
#: 2 shared cores was 4x the quiet time in CI).
READ_CPU_SECONDS = 5.0
_CODE_DIRS = tuple({sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib", "purelib",
                                                      "platlib")})
_WATCH = {"open", "socket.connect", "socket.getaddrinfo", "urllib.Request", "subprocess.Popen",
          "os.system", "os.exec", "os.posix_spawn"}
_events: list[tuple[str, tuple]] = []
_recording = [False]


def _hook(event: str, args: tuple) -> None:
    if _recording[0] and event in _WATCH:
        _events.append((event, args))


sys.addaudithook(_hook)  # process-wide and permanent; it records only while _recording is set


def _read_watched(path: Path) -> tuple[object, list[tuple[str, tuple]]]:
    """read_svg(path) -> (drawing or the ToonrigError, what else it opened or contacted)."""
    _events.clear()
    _recording[0] = True
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a numpy RuntimeWarning would reach the user
            try:
                got: object = read_svg(path)
            except ToonrigError as error:
                got = error
    finally:
        _recording[0] = False
    others = []
    for event, args in _events:
        if event == "open":
            name = args[0]
            if isinstance(name, int) or Path(str(name)) == path:
                continue
            if str(name).startswith(_CODE_DIRS) or str(name).endswith((".py", ".pyc", ".so")):
                continue  # a lazy import, not data
        others.append((event, args))
    return got, others


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> list[make_corpus.Case]:
    return make_corpus.write_generated(tmp_path_factory.mktemp("generated"))


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    for case in make_corpus.committed_good():  # lazy imports happen here, not while watched
        read_svg(case.path)


def _bad_cases(generated: list[make_corpus.Case]) -> list[make_corpus.Case]:
    return [c for c in make_corpus.committed_bad() + generated if c.stage == "read"]


def test_corpus_files_on_disk_match_the_generator() -> None:
    for name, (data, _) in make_corpus.BAD.items():
        assert (make_corpus.BAD_DIR / name).read_bytes() == data, name
    for name, data in make_corpus.GOOD.items():
        assert (make_corpus.GOOD_DIR / name).read_bytes() == data, name
    assert len(make_corpus.BAD) >= 30


@pytest.mark.parametrize("name", sorted(make_corpus.BAD))
def test_committed_bad_file_is_refused_clearly(name: str) -> None:
    case = next(c for c in make_corpus.committed_bad() if c.name == name)
    start = time.process_time()
    got, others = _read_watched(case.path)
    assert time.process_time() - start < READ_CPU_SECONDS
    assert isinstance(got, (SvgError, LimitError)), f"{name} was read: {got}"
    message = str(got)
    assert "\n" not in message and message.startswith(str(case.path) + ": ")
    assert case.expect in message
    assert others == []
    assert "root:" not in message  # nothing of /etc/passwd


def test_generated_bad_files_are_refused_clearly(generated) -> None:
    for case in _bad_cases(generated):
        if case.name in make_corpus.BAD:
            continue
        start = time.process_time()
        got, others = _read_watched(case.path)
        assert time.process_time() - start < READ_CPU_SECONDS, case.name
        assert isinstance(got, (SvgError, LimitError)), case.name
        assert case.expect in str(got) and "\n" not in str(got), (case.name, str(got))
        assert others == [], case.name


def test_limit_errors_are_limit_errors(generated) -> None:
    kinds = {c.name: type(_read_watched(c.path)[0]) for c in generated}
    for name in ("huge_file.svg", "too_many_curves.svg", "gzip_bomb.svgz"):
        assert kinds[name] is LimitError, name
    for name in ("deep_nesting.svg", "named_pipe.svg", "a_folder.svg", "missing.svg"):
        assert kinds[name] is SvgError, name


def test_too_many_samples_reads_and_the_solver_refuses_it_at_once(generated) -> None:
    from toonrig.core.solver import iter_solve

    case = next(c for c in generated if c.name == "too_many_samples.svg")
    drawing = read_svg(case.path)
    start = time.process_time()
    with pytest.raises(LimitError, match="samples exceed the limit"):
        next(iter_solve(drawing, drawing, DEFAULT_CONFIG.replace(**dict(case.settings))))
    assert time.process_time() - start < READ_CPU_SECONDS


@pytest.mark.parametrize("name", sorted(make_corpus.GOOD))
def test_odd_but_valid_file_reads(name: str) -> None:
    got, others = _read_watched(make_corpus.GOOD_DIR / name)
    assert not isinstance(got, Exception), got
    assert got.n_curves >= 1 and others == []


def test_odd_files_read_the_same_geometry() -> None:
    good = make_corpus.GOOD_DIR
    plain = read_svg(good / "utf8_bom.svg").curves
    for name in ("utf16_bom.svg", "utf16_no_bom.svg"):
        assert read_svg(good / name).curves.tolist() == plain.tolist(), name
    assert "Café" in read_svg(good / "utf16_bom.svg").document.decode("utf-16")
    arc = read_svg(good / "zero_radius_arc.svg")  # a zero radius arc is a straight line
    assert arc.curves[0, 0].tolist() == [10, 10] and arc.curves[0, 3].tolist() == [50, 50]
    no_vb = read_svg(good / "no_viewbox.svg")  # the viewBox: the control points' extent
    assert no_vb.viewbox.tolist() == [10, 0, 80, 50]
    assert read_svg(good / "compressed.svgz").n_curves == 5
    assert read_svg(good / "square_40_curves.svg").n_curves == 40
    ext = read_svg(good / "external_use_ignored.svg")
    assert ext.n_curves == 2 and any("external reference" in w for w in ext.warnings)


def test_limits_come_from_the_config(tmp_path) -> None:
    line = '<path d="M 0 0 L 10 10"/>'
    cases = {
        "size": (f'<svg {make_corpus.NS}>{line}<!--{"x" * 100}--></svg>', "larger than 100",
                 Config(max_file_bytes=100)),
        "curves": (f'<svg {make_corpus.NS}>{line * 4}</svg>', "more than 3 curves",
                   Config(max_curves=3)),
        "depth": (f'<svg {make_corpus.NS}><g><g><g>{line}</g></g></g></svg>', "deeper than 2",
                  Config(max_nesting_depth=2)),
        "visits": (f'<svg {make_corpus.NS}>{"<g/>" * 6}{line}</svg>', "more than 5 elements",
                   Config(svg_max_visits=5)),
        "coords": (f'<svg {make_corpus.NS}><path d="M 0 0 L 60 0"/></svg>', "too large",
                   Config(max_coordinate=50.0)),
        "extent": (f'<svg {make_corpus.NS}><path d="M 0 0 L 0.001 0"/></svg>', "no extent",
                   Config(min_extent=0.01)),
    }
    for key, (text, expect, small) in cases.items():
        parse_svg(text.encode(), Path(key))  # fine with the defaults
        with pytest.raises(ToonrigError, match=expect):
            parse_svg(text.encode(), Path(key), small)
        (tmp_path / f"{key}.svg").write_text(text)
        with pytest.raises(ToonrigError, match=expect):
            read_svg(tmp_path / f"{key}.svg", small)


def test_the_watch_would_see_another_file_being_opened(monkeypatch) -> None:
    from toonrig.core.svg import reader

    def nosy(data, source=None, config=DEFAULT_CONFIG):
        Path("/etc/hostname").read_bytes()
        raise SvgError(f"{source}: refused")

    monkeypatch.setattr(reader, "parse_svg", nosy)
    got, others = _read_watched(make_corpus.GOOD_DIR / "single_curve.svg")
    assert isinstance(got, SvgError)
    assert [args[0] for event, args in others if event == "open"] == ["/etc/hostname"]
