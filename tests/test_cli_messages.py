"""Messages of the command line that say what is wrong and what to do (issue 19, item 2)."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pytest

from toonrig.core import cli
from toonrig.core.cli_messages import closest, did_you_mean, same_drawing
from toonrig.core.config import Config
from toonrig.core.errors import LimitError
from toonrig.core.export import frame_name
from toonrig.core.svg import parse_svg
from toonrig.resources import example_pairs

PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"
NS = 'xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"'


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("toonrig: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def rig_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("msg")  # a rig names SVGs in its folder or below
    ref, de = (Path(shutil.copy(p, folder / p.name)) for p in example_pairs()["arm"])
    out = folder / "arm.rig.json"
    assert cli.main(["rig", str(ref), str(de), "-o", str(out), "--iterations", "1", "-q"]) == 0
    return out


@pytest.mark.parametrize(("magic", "kind"), [
    (PNG, "a PNG image"), (b"\xff\xd8\xff\xe0\x00\x10JFIF", "a JPEG image"),
    (b"%PDF-1.7\n", "a PDF document"), (b"GIF89a\x01\x00", "a GIF image"),
    (b"RIFF\x00\x00\x00\x00WEBPVP8 ", "a WebP image"),
    (b'{"format": "toonrig.rig", "version": 1}', "a JSON file (a rig file?"),
])
def test_a_picture_passed_as_svg_says_what_it_is(tmp_path, capsys, magic, kind) -> None:
    bad = tmp_path / "drawing.svg"
    bad.write_bytes(magic + bytes(200))
    _, de = example_pairs()["arm"]
    code, _, err = run(["rig", bad, de, "-o", tmp_path / "x.rig.json"], capsys)
    line = one_error(err)
    assert code == 1 and f"drawing.svg: this is {kind}" in line and "not an SVG file" in line
    assert "XML" not in line


def test_a_mistyped_command_or_option_suggests_the_right_one(capsys) -> None:
    for word, right in (("rigg", "rig"), ("exprt", "export"), ("poze", "pose")):
        code, _, err = run([word, "a.svg", "b.svg", "-o", "x"], capsys)
        assert code == 2 and f"unknown command '{word}' (did you mean '{right}'?)" in one_error(err)
    code, _, err = run(["--verison"], capsys)
    assert code == 2 and "did you mean '--version'" in one_error(err)


def test_an_unknown_parameter_names_the_closest_ones(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    for item, near in (("nosuch=3", "the closest are"), ("samples=3", "'samples_per_curve'"),
                       ("labelcost=2", "did you mean 'label_cost'?")):
        code, _, err = run(["rig", ref, de, "-o", tmp_path / "x.rig.json", "--set", item],
                           capsys)
        line = one_error(err)
        name = item.split("=")[0].replace("-", "_")
        assert code == 2 and f"no parameter named '{name}'" in line and near in line
    assert closest("max_curve", ["max_curves", "seed"]) == ["max_curves"]
    assert did_you_mean(["a", "b", "c"]) == " (did you mean 'a', 'b' or 'c'?)"


def test_limit_messages_name_the_setting_that_raises_them() -> None:
    body = "".join(f'<path d="M{i} 0 L{i} 9"/>' for i in range(5))
    with pytest.raises(LimitError, match=r"more than 3 curves \(the max_curves setting; e\.g\. "
                                         r"--set max_curves=6\)"):
        parse_svg(f"<svg {NS}>{body}</svg>".encode(), None, Config(max_curves=3))
    with pytest.raises(LimitError, match="--set max_file_bytes="):
        parse_svg(f"<svg {NS}>{body}</svg>".encode(), None, Config(max_file_bytes=50))
    with pytest.raises(LimitError, match="--set svg_max_visits="):
        parse_svg(f"<svg {NS}><g><g>{body}</g></g></svg>".encode(), None,
                  Config(svg_max_visits=2))


def test_pose_writes_a_png_for_png_and_refuses_other_suffixes(rig_file, tmp_path, capsys):
    code, _, err = run(["pose", rig_file, "--t", "0.5", "-o", tmp_path / "half.png",
                        "--size", "80"], capsys)
    assert code == 0, err
    data = (tmp_path / "half.png").read_bytes()
    assert data.startswith(PNG[:8])
    from PIL import Image

    assert max(Image.open(tmp_path / "half.png").size) == 80
    for name in ("half.gif", "half.jpg", "half"):
        code, _, err = run(["pose", rig_file, "--t", "0.5", "-o", tmp_path / name], capsys)
        assert code == 2 and "pose writes .svg or .png files" in one_error(err)
        assert not (tmp_path / name).exists()
    assert "--format gif" in run(["pose", rig_file, "--t", "0", "-o", tmp_path / "a.gif"],
                                 capsys)[2]


def test_options_that_do_nothing_for_the_format_say_so(rig_file, tmp_path, capsys) -> None:
    code, _, err = run(["pose", rig_file, "--t", "0.5", "-o", tmp_path / "a.svg", "--size",
                        "90"], capsys)
    assert code == 0 and "warning: --size does nothing for SVG output" in err
    code, _, err = run(["export", rig_file, "-o", tmp_path / "f", "--inbetweens", "1",
                        "--size", "90", "--fps", "5"], capsys)
    assert code == 0
    assert "warning: --size does nothing for SVG output" in err
    assert "warning: --fps does nothing for SVG output" in err
    code, _, err = run(["export", rig_file, "-o", tmp_path / "g", "--inbetweens", "1",
                        "--format", "gif", "--size", "40", "--fps", "5"], capsys)
    assert code == 0 and "does nothing" not in err
    code, _, err = run(["export", rig_file, "-o", tmp_path / "h", "--inbetweens", "1",
                        "--size", "40", "-q"], capsys)
    assert code == 0 and err == ""


def test_the_same_drawing_as_both_keys_stops_unless_allowed(tmp_path, capsys) -> None:
    ref, _ = example_pairs()["arm"]
    twin = tmp_path / "twin.svg"
    shutil.copy(ref, twin)
    out = tmp_path / "x.rig.json"
    code, _, err = run(["rig", ref, ref, "-o", out], capsys)
    assert code == 2 and "are the same file" in one_error(err) and "--allow-same" in err
    code, _, err = run(["rig", ref, twin, "-o", out], capsys)
    assert code == 2 and "have identical contents" in one_error(err)
    assert not out.exists()
    code, _, err = run(["rig", ref, twin, "-o", out, "--allow-same", "--iterations", "1", "-q"],
                       capsys)
    assert code == 0 and out.exists()
    assert same_drawing(ref, tmp_path / "missing.svg") is None


def test_inbetweens_have_an_upper_bound_that_can_be_raised(rig_file, tmp_path, capsys) -> None:
    code, _, err = run(["export", rig_file, "-o", tmp_path / "f", "--inbetweens", "100000"],
                       capsys)
    line = one_error(err)
    assert code == 2 and "--inbetweens 100000 would write 100002 files" in line
    assert "--max-inbetweens 100000" in line and not (tmp_path / "f").exists()
    code, _, err = run(["export", rig_file, "-o", tmp_path / "f", "--inbetweens", "3",
                        "--max-inbetweens", "2"], capsys)
    assert code == 2
    code, _, _ = run(["export", rig_file, "-o", tmp_path / "f", "--inbetweens", "3",
                      "--max-inbetweens", "3", "-q"], capsys)
    assert code == 0 and len(list((tmp_path / "f").iterdir())) == 5


def test_frame_numbers_are_padded_to_the_count_so_names_sort(rig_file, tmp_path, capsys):
    assert frame_name(7, "svg", 12) == "frame_0007.svg"
    assert frame_name(7, "png", 10_002) == "frame_00007.png"
    assert frame_name(9_999, "svg", 10_000) == "frame_9999.svg"
    names = [frame_name(i, "svg", 123_456) for i in range(0, 123_456, 997)]
    assert names == sorted(names)
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "frame_00007.svg").write_text("from a 10,000-frame export")
    assert run(["export", rig_file, "-o", folder, "--inbetweens", "1", "-q"], capsys)[0] == 0
    assert sorted(p.name for p in folder.iterdir()) == [f"frame_000{i}.svg" for i in range(3)]


def test_version_and_help_for_every_option(capsys) -> None:
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.startswith("toonrig ") and out.split()[1][0].isdigit()
    main, app = cli._build_parsers()
    parsers = [main, app]
    for action in main._actions:
        if isinstance(action, argparse._SubParsersAction):
            parsers += list(action.choices.values())
    missing = [f"{p.prog} {a.option_strings or a.dest}" for p in parsers for a in p._actions
               if not a.help or a.help == argparse.SUPPRESS]
    assert missing == []
    code, out, _ = run(["export", "--help"], capsys)
    assert "--easing" in out and "ease-in-out" in out and "--max-inbetweens" in out


def test_reader_warnings_name_the_file_once(tmp_path, capsys) -> None:
    de = Path(shutil.copy(example_pairs()["arm"][1], tmp_path / "arm_def.svg"))
    odd = tmp_path / "lamp_ref.svg"
    odd.write_text(f'<svg {NS}><style>@import url(a.css); path {{ fill: red }}</style>'
                   '<text>hi</text><path d="M10 10 L50 50 L90 10"/></svg>')
    code, _, err = run(["rig", odd, de, "-o", tmp_path / "x.rig.json", "--iterations", "1"],
                       capsys)
    assert code == 0, err
    warnings = [line for line in err.splitlines() if "warning:" in line]
    assert any("CSS @import ignored" in w for w in warnings)
    assert warnings and all(w.count("lamp_ref.svg") == 1 for w in warnings)


@pytest.mark.parametrize("argv, words", [
    (["export", "{rig}", "-o", "{tmp}/l.json", "--format", "lottie", "--fps", "inf"],
     "--fps must be 0.01 to 1000"),
    (["export", "{rig}", "-o", "{tmp}/g", "--format", "gif", "--fps", "1e-300"],
     "--fps must be 0.01 to 1000"),
    (["pose", "{rig}", "--t", "0.5", "-o", "{tmp}/p.png", "--size", "100000"],
     "--size must be 1 to 16384 pixels"),
])
def test_frame_rates_and_sizes_beyond_the_formats_are_one_line(rig_file, tmp_path, capsys,
                                                               argv, words) -> None:
    code, _, err = run([a.format(rig=rig_file, tmp=tmp_path) for a in argv], capsys)
    assert code == 2 and words in one_error(err)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("command", ["export", "pose", "rig"])
def test_an_empty_output_path_is_refused(rig_file, tmp_path, capsys, command) -> None:
    argv = {"export": ["export", rig_file, "-o", ""],
            "pose": ["pose", rig_file, "--t", "0.5", "-o", ""],
            "rig": ["rig", "--from", rig_file, "-o", " "]}[command]
    code, _, err = run(argv, capsys)
    assert code == 2 and "-o/--output: an empty path" in one_error(err)
