"""The toonrig command line on a bundled example: rig, export, pose, app launch and errors."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from toonrig.core import cli
from toonrig.core.config import Config
from toonrig.core.rigfile import load_rig
from toonrig.core.svg import read_svg
from toonrig.resources import example_pairs


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def copied_pair(name: str, folder: Path) -> tuple[Path, Path]:
    """The example pair copied into ``folder`` (a rig may only name SVGs in its folder)."""
    pair = []
    for path in example_pairs()[name]:
        (folder / Path(path).name).write_bytes(Path(path).read_bytes())
        pair.append(folder / Path(path).name)
    return pair[0], pair[1]


@pytest.fixture(scope="module")
def rig_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    ref, de = copied_pair("arm", folder)
    out = folder / "arm.rig.json"
    code = cli.main(["rig", str(ref), str(de), "-o", str(out), "--iterations", "2", "-q"])
    assert code == 0
    return out


def test_help_is_fast_and_imports_nothing_heavy() -> None:
    code = (
        "import sys\n"
        "from toonrig.core import cli\n"
        "for argv in (['--help'], ['rig', '--help'], ['export', '--help'], ['pose', '-h']):\n"
        "    assert cli.main(argv) == 0\n"
        "heavy = [m for m in ('cvxpy', 'scipy', 'PySide6', 'numpy') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for word in ("rig", "export", "pose", "--inbetweens", "--samples-per-curve", "--t"):
        assert word in done.stdout


def test_rig_command_reports_progress_and_writes_a_loadable_rig(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    out = tmp_path / "a.rig.json"
    code, _, err = run(["rig", ref, de, "-o", out, "--iterations", "1", "--seed", "4",
                        "--label-cost", "300", "--samples-per-curve", "6"], capsys)
    assert code == 0
    # --iterations counts the whole-curve iterations; the sample-level ones follow
    total = 1 + Config().sample_label_iterations
    assert f"iteration 1/{total}" in err and "wrote" in err
    assert "outside its folder" in err and "--allow-outside" in err
    rig = load_rig(out, allow_outside=True)
    assert rig.config.seed == 4 and rig.config.label_cost == 300.0
    assert rig.config.samples_per_curve == 6 and rig.n_handles >= 1
    np.testing.assert_allclose(rig.weights.sum(1), 1.0)


def test_export_svg_png_gif_and_clusters(rig_file, tmp_path, capsys) -> None:
    code, _, err = run(["export", rig_file, "-o", tmp_path / "svg", "--inbetweens", "2",
                        "--clusters", "--easing", "ease-out"], capsys)
    assert code == 0, err
    names = sorted(p.name for p in (tmp_path / "svg").iterdir())
    assert names == ["clusters.svg"] + [f"frame_000{i}.svg" for i in range(4)]
    rig = load_rig(rig_file)
    mid = read_svg(tmp_path / "svg" / "frame_0001.svg")
    np.testing.assert_allclose(mid.curves, rig.frame(1 / 3, "ease-out"), atol=1e-3)
    code, _, err = run(["export", rig_file, "-o", tmp_path / "png", "--inbetweens", "1",
                        "--format", "png", "--size", "64", "-q"], capsys)
    assert code == 0 and err == ""
    assert len(list((tmp_path / "png").glob("frame_*.png"))) == 3
    code, _, _ = run(["export", rig_file, "-o", tmp_path / "gif", "--inbetweens", "1",
                      "--format", "gif", "--size", "64", "-q"], capsys)
    assert code == 0 and (tmp_path / "gif" / "animation.gif").stat().st_size > 0


def test_pose_writes_one_frame(rig_file, tmp_path, capsys) -> None:
    out = tmp_path / "half.svg"
    code, _, err = run(["pose", rig_file, "--t", "0.5", "-o", out], capsys)
    assert code == 0, err
    rig = load_rig(rig_file)
    np.testing.assert_allclose(read_svg(out).curves, rig.frame(0.5), atol=1e-3)
    code, _, err = run(["pose", rig_file, "--t", "0", "-o", out], capsys)
    np.testing.assert_allclose(read_svg(out).curves, rig.reference.curves, atol=1e-6)


@pytest.mark.parametrize("argv, status, words", [
    (["rig", "missing_ref.svg", "missing_def.svg", "-o", "x.rig.json"], 1, "missing_ref.svg"),
    (["rig", "a.svg"], 2, "required"),
    (["export", "{rig}", "-o", "{tmp}/o", "--inbetweens", "-3"], 2, "--inbetweens"),
    (["pose", "{rig}", "--t", "2", "-o", "{tmp}/p.svg"], 2, "--t must be in [0, 1]"),
    (["pose", "{rig}", "--t", "0.5", "-o", "{tmp}/no/such/dir/p.svg"], 1, "does not exist"),
    (["pose", "{tmp}/corrupt.rig.json", "--t", "0.5", "-o", "{tmp}/p.svg"], 1, "not JSON"),
    (["pose", "{rig}", "--t", "0.5", "--posed", "-o", "{tmp}/p.svg"], 1, "holds no pose"),
    (["export", "{rig}", "-o", "{tmp}/o", "--inbetweens", "1", "--format", "jpg"], 2, "jpg"),
    (["rig", "{ref}", "{def}", "-o", "{tmp}/r.json", "--iterations", "0"], 2, "iterations"),
    (["--frobnicate"], 2, "--frobnicate"),
    (["exprot", "x.rig.json"], 2, "unknown command 'exprot'"),
    (["rig", "{ref}", "{def}", "-o", "{tmp}/r.json", "--set", "label_cost=abc"], 2, "label_cost"),
    (["rig", "{ref}", "{def}", "-o", "{tmp}/r.json", "--set", "nonsense=1"], 2,
     "no parameter named 'nonsense'"),
    (["rig", "{ref}", "{def}", "-o", "{tmp}/r.json", "--set", "nonsense"], 2, "NAME=VALUE"),
    (["nothing_here.svg"], 1, "nothing_here.svg"),
])
def test_errors_are_one_line_without_traceback(rig_file, tmp_path, capsys, argv, status,
                                                words) -> None:
    (tmp_path / "corrupt.rig.json").write_text('{"format": "toonrig.rig", "vers')
    ref, de = example_pairs()["arm"]
    argv = [a.format(rig=rig_file, tmp=tmp_path, ref=ref, **{"def": de}) for a in argv]
    code, out, err = run(argv, capsys)
    assert code == status
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("toonrig: error:"), err
    assert words in lines[0]
    assert "Traceback" not in err and out == ""
    assert not (tmp_path / "p.svg").exists()


def test_bare_command_and_two_files_launch_the_app(monkeypatch, capsys) -> None:
    calls = []
    fake = types.ModuleType("toonrig.app.main")
    fake.run = lambda ref, de: calls.append((ref, de)) or 0
    monkeypatch.setitem(sys.modules, "toonrig.app.main", fake)
    ref, de = example_pairs()["arm"]
    assert cli.main([]) == 0
    assert cli.main([str(ref), str(de)]) == 0
    assert calls == [(None, None), (str(ref), str(de))]


def test_console_script_runs(rig_file, tmp_path) -> None:
    exe = Path(sys.executable).with_name("toonrig")
    done = subprocess.run([str(exe), "pose", str(rig_file), "--t", "1", "-o",
                           str(tmp_path / "end.svg")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "end.svg").read_bytes().startswith(b"<?xml")


def test_set_option_reaches_the_config(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    out = tmp_path / "arm.rig.json"
    code, _, err = run(["rig", ref, de, "-o", out, "-q", "--iterations", "1",
                        "--set", "label_cost=123.5", "--set", "mutual_pairs_only=false"], capsys)
    assert code == 0, err
    rig = load_rig(out, allow_outside=True)
    assert rig.config.label_cost == 123.5 and rig.config.mutual_pairs_only is False


def test_a_shorter_export_removes_the_stale_frames_of_a_longer_one(rig_file, tmp_path, capsys):
    folder = tmp_path / "frames"
    assert run(["export", rig_file, "-o", folder, "--inbetweens", "6", "-q"], capsys)[0] == 0
    assert len(list(folder.glob("frame_*.svg"))) == 8
    (folder / "notes.txt").write_text("keep me")
    assert run(["export", rig_file, "-o", folder, "--inbetweens", "2", "-q"], capsys)[0] == 0
    assert sorted(p.name for p in folder.glob("frame_*.svg")) == [
        f"frame_{i:04d}.svg" for i in range(4)]
    assert (folder / "notes.txt").read_text() == "keep me"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland displays only")
def test_the_app_without_a_display_gives_one_line(monkeypatch) -> None:
    code = (
        "import os, sys\n"
        "for k in ('DISPLAY', 'WAYLAND_DISPLAY', 'QT_QPA_PLATFORM'): os.environ.pop(k, None)\n"
        "from toonrig.core.cli import main\n"
        "sys.exit(main([]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("toonrig: error: no display") and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1


def test_a_failed_weights_qp_is_a_warning_even_with_quiet(tmp_path, capsys, monkeypatch) -> None:
    from toonrig.core import weights as weights_module

    monkeypatch.setattr(weights_module, "_solve_qp", lambda *a, **k: (None, "infeasible"))
    ref, de = copied_pair("arm", tmp_path)
    out = tmp_path / "a.rig.json"
    code, _, err = run(["rig", ref, de, "-o", out, "--iterations", "1", "-q"], capsys)
    assert code == 0
    assert load_rig(out, allow_outside=True).n_handles >= 2  # there was a QP to fail
    assert "warning: the skinning-weights QP did not solve (infeasible)" in err
